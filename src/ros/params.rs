//! The monitor's parameters as ROS 2 values: the conversion of
//! [`crate::params`] (the DDS-free table, files and validation) to the
//! `ros2_client` parameter types the node declares and its services answer with.
//!
//! Must not: define, read or check parameters (that is `crate::params`).

use crate::params::args::ParamValue;
use crate::params::{MonitorParams, PARAMETERS};

/// A parameter value as `ros2_client` declares it.
pub fn to_ros(v: ParamValue) -> ros2_client::parameters::ParameterValue {
    use ros2_client::parameters::ParameterValue as V;
    match v {
        ParamValue::Bool(b) => V::Boolean(b),
        ParamValue::Integer(i) => V::Integer(i),
        ParamValue::Double(d) => V::Double(d),
        ParamValue::String(s) => V::String(s),
        ParamValue::BoolArray(a) => V::BooleanArray(a),
        ParamValue::IntegerArray(a) => V::IntegerArray(a),
        ParamValue::DoubleArray(a) => V::DoubleArray(a),
        ParamValue::StringArray(a) => V::StringArray(a),
    }
}

/// The parameters as the node declares them, in [`PARAMETERS`] order.
pub fn declared_parameters(params: &MonitorParams) -> Vec<ros2_client::parameters::Parameter> {
    PARAMETERS
        .iter()
        .map(|p| ros2_client::parameters::Parameter {
            name: p.name.to_string(),
            value: to_ros(p.get(params)),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_declared_with_its_value_in_table_order() {
        let p = MonitorParams::default();
        let declared = declared_parameters(&p);
        assert_eq!(declared.len(), PARAMETERS.len());
        for (d, param) in declared.iter().zip(PARAMETERS) {
            assert_eq!(d.name, param.name);
            assert_eq!(d.value, to_ros(param.get(&p)));
        }
        assert_eq!(declared[8].name, "speed_deadband_rpm");
        assert_eq!(
            declared[8].value,
            ros2_client::parameters::ParameterValue::Double(5.0)
        );
    }
}
