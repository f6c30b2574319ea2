//! The node's parameter services, answered from the declared table.
//!
//! Owns: the six `rcl_interfaces` services of a ROS 2 node —
//! `get_parameters`, `get_parameter_types`, `list_parameters` (rclcpp's
//! prefix/depth rule), `describe_parameters`, `set_parameters` and
//! `set_parameters_atomically` — and the descriptor of each parameter: its
//! type, the table's one-line meaning (with its unit), its range where it
//! has one, the accepted spellings of a choice, and read-only. ros2-client's
//! own services describe every parameter as "(description missing, not
//! implemented)" and writable, so the node turns them off and runs these.
//!
//! Every parameter is read-only at run time: a set to the current value
//! succeeds (as rclcpp's read-only check allows), any other is refused with
//! the way to change it (restart with `-p`); nothing is ever changed, so no
//! `/parameter_events` change is published.
//!
//! Must not: hold anything but the values the node was started with.

use std::collections::BTreeMap;

use futures::StreamExt;
use ros2_client::parameters::{raw, Parameter, ParameterValue};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, Server, ServiceMapping, ServiceTypeName};

use crate::params::{ParamRange, PARAMETERS};

/// One declared parameter: its value and its descriptor.
#[derive(Clone, Debug)]
pub struct Declared {
    /// The value the node runs with.
    pub value: ParameterValue,
    /// What `describe_parameters` answers.
    pub descriptor: raw::ParameterDescriptor,
}

/// The descriptor of `name` with `value`, from [`PARAMETERS`] (a parameter not in the
/// table is described by its type alone).
pub fn descriptor(name: &str, value: &ParameterValue) -> raw::ParameterDescriptor {
    let entry = PARAMETERS.iter().find(|p| p.name == name);
    let mut constraints = Vec::new();
    let mut floating_point_range = Vec::new();
    let mut integer_range = Vec::new();
    if let Some(p) = entry {
        let choices = p.choices();
        if !choices.is_empty() {
            constraints.push(format!("one of: {}", choices.join(", ")));
        }
        match p.range {
            ParamRange::None => {}
            ParamRange::AtLeast(min) => {
                constraints.push(format!("finite, ≥ {min}"));
                floating_point_range.push(raw::FloatingPointRange {
                    from_value: min,
                    to_value: f64::MAX,
                    step: 0.0,
                });
            }
            ParamRange::Positive => {
                // The ROS range is closed: it cannot say "> 0", the constraint text does.
                constraints.push("finite, > 0".to_string());
                floating_point_range.push(raw::FloatingPointRange {
                    from_value: 0.0,
                    to_value: f64::MAX,
                    step: 0.0,
                });
            }
            ParamRange::IntAtLeast(min) => {
                constraints.push(format!("≥ {min}"));
                integer_range.push(raw::IntegerRange {
                    from_value: min,
                    to_value: i64::MAX,
                    step: 1,
                });
            }
            ParamRange::IntBetween(min, max) => {
                constraints.push(format!("{min}..={max}"));
                integer_range.push(raw::IntegerRange {
                    from_value: min,
                    to_value: max,
                    step: 1,
                });
            }
        }
        if let Some(more) = p.constraints {
            constraints.push(more.to_string());
        }
    }
    raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: ParameterValue::to_parameter_type_raw(value),
        description: entry.map_or("", |p| p.description).to_string(),
        additional_constraints: constraints.join("; "),
        read_only: true,
        dynamic_typing: false,
        floating_point_range,
        integer_range,
    }
}

/// The answers, from the declared values (pure; the servers call these).
#[derive(Clone, Debug, Default)]
pub struct ParameterTable {
    declared: BTreeMap<String, Declared>,
}

impl ParameterTable {
    /// The table of `parameters` as declared.
    pub fn new(parameters: &[Parameter]) -> ParameterTable {
        let declared = (parameters.iter())
            .map(|p| {
                let d = Declared {
                    value: p.value.clone(),
                    descriptor: descriptor(&p.name, &p.value),
                };
                (p.name.clone(), d)
            })
            .collect();
        ParameterTable { declared }
    }

    /// `get_parameters`: each value, NOT_SET for an unknown name.
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        (names.iter())
            .map(|n| match self.declared.get(n) {
                Some(d) => raw::ParameterValue::from(d.value.clone()),
                None => raw::ParameterValue::from(ParameterValue::NotSet),
            })
            .collect()
    }

    /// `get_parameter_types`: each type, NOT_SET (0) for an unknown name.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        (names.iter())
            .map(|n| match self.declared.get(n) {
                Some(d) => d.descriptor.r#type,
                None => raw::ParameterType::NOT_SET,
            })
            .collect()
    }

    /// `describe_parameters`: each descriptor; an unknown name gets a NOT_SET
    /// descriptor saying so.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        (names.iter())
            .map(|n| match self.declared.get(n) {
                Some(d) => d.descriptor.clone(),
                None => raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: raw::ParameterType::NOT_SET,
                    description: "not a parameter of this node".to_string(),
                    additional_constraints: String::new(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: Vec::new(),
                    integer_range: Vec::new(),
                },
            })
            .collect()
    }

    /// `list_parameters`, as rclcpp: with no prefixes, the names with fewer than
    /// `depth` dots (0 = any); else the names equal to a prefix or under `prefix.`
    /// within `depth` more levels. `prefixes` are the namespaces of the names listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let within = |levels: usize| depth == 0 || (levels as u64) < depth;
        let mut result = ListParametersResult {
            names: Vec::new(),
            prefixes: Vec::new(),
        };
        for name in self.declared.keys() {
            let all = prefixes.is_empty() && within(name.matches('.').count());
            let under = prefixes.iter().any(|prefix| {
                name == prefix
                    || (name.strip_prefix(prefix.as_str()))
                        .and_then(|rest| rest.strip_prefix('.'))
                        .is_some_and(|rest| within(rest.matches('.').count() + 1))
            });
            if all || under {
                result.names.push(name.clone());
                if let Some((namespace, _)) = name.rsplit_once('.') {
                    if !result.prefixes.iter().any(|p| p == namespace) {
                        result.prefixes.push(namespace.to_string());
                    }
                }
            }
        }
        result
    }

    /// Whether `name` may be set to `value`: only to the value it has.
    pub fn check_set(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        match self.declared.get(name) {
            Some(d) if d.value == *value => Ok(()),
            Some(_) => Err(format!(
                "parameter '{name}' is read-only at run time; restart the node with -p {name}:=<value>"
            )),
            None => Err(format!("'{name}' is not a parameter of this node")),
        }
    }

    fn result(r: Result<(), String>) -> raw::SetParametersResult {
        match r {
            Ok(()) => raw::SetParametersResult {
                successful: true,
                reason: String::new(),
            },
            Err(reason) => raw::SetParametersResult {
                successful: false,
                reason,
            },
        }
    }

    /// `set_parameters`: one result per parameter.
    pub fn set(&self, parameters: &[raw::Parameter]) -> Vec<raw::SetParametersResult> {
        (parameters.iter())
            .map(|p| {
                let value = ParameterValue::from(p.value.clone());
                Self::result(self.check_set(&p.name, &value))
            })
            .collect()
    }

    /// `set_parameters_atomically`: all or none (none, unless every value is unchanged).
    pub fn set_atomically(&self, parameters: &[raw::Parameter]) -> raw::SetParametersResult {
        let first_refusal = (parameters.iter())
            .map(|p| self.check_set(&p.name, &ParameterValue::from(p.value.clone())))
            .find(Result::is_err);
        Self::result(first_refusal.unwrap_or(Ok(())))
    }
}

/// The six servers and the table they answer from.
pub struct ParameterServices {
    table: ParameterTable,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
}

impl ParameterServices {
    /// Creates the services of `node` (named `<node fq name>/<service>`, the mapping
    /// and QoS rmw uses) answering from `parameters`.
    pub fn create(
        node: &mut ros2_client::Node,
        parameters: &[Parameter],
    ) -> Result<ParameterServices, String> {
        let fqn = node.fully_qualified_name();
        // rmw's service profile: reliable, volatile, keep last (ros2-client's own).
        let qos = ros2_client::QosProfile::publisher_default()
            .history(ros2_client::qos::History::KeepLast { depth: 1 });
        macro_rules! server {
            ($service:literal, $type:literal) => {{
                let name =
                    Name::new(&fqn, $service).map_err(|e| format!("{fqn}/{}: {e:?}", $service))?;
                node.create_server(
                    ServiceMapping::Enhanced,
                    &name,
                    &ServiceTypeName::new("rcl_interfaces", $type),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| format!("service {fqn}/{}: {e}", $service))?
            }};
        }
        Ok(ParameterServices {
            table: ParameterTable::new(parameters),
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            list: server!("list_parameters", "ListParameters"),
            describe: server!("describe_parameters", "DescribeParameters"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
        })
    }

    /// Answers requests until the task is dropped. A request that cannot be read
    /// or answered is logged and the service goes on.
    pub async fn serve(self) {
        let t = &self.table;
        let mut get = self.get.receive_request_stream();
        let mut types = self.types.receive_request_stream();
        let mut list = self.list.receive_request_stream();
        let mut describe = self.describe.receive_request_stream();
        let mut set = self.set.receive_request_stream();
        let mut set_atomically = self.set_atomically.receive_request_stream();
        // One request (or why it could not be read), answered through `$server`.
        macro_rules! answer {
            ($request:expr, $server:expr, $service:literal, |$req:ident| $answer:expr) => {
                match $request {
                    Ok((id, $req)) => {
                        if let Err(e) = $server.async_send_response(id, $answer).await {
                            tracing::warn!("parameter service {}: {e:?}", $service);
                        }
                    }
                    Err(e) => tracing::warn!("parameter service {}: {e:?}", $service),
                }
            };
        }
        loop {
            futures::select! {
                r = get.select_next_some() => answer!(r, self.get, "get_parameters",
                    |req| GetParametersResponse { values: t.get(&req.names) }),
                r = types.select_next_some() => answer!(r, self.types, "get_parameter_types",
                    |req| GetParameterTypesResponse { values: t.types(&req.names) }),
                r = list.select_next_some() => answer!(r, self.list, "list_parameters",
                    |req| ListParametersResponse { result: t.list(&req.prefixes, req.depth) }),
                r = describe.select_next_some() => answer!(r, self.describe, "describe_parameters",
                    |req| DescribeParametersResponse { values: t.describe(&req.names) }),
                r = set.select_next_some() => answer!(r, self.set, "set_parameters",
                    |req| SetParametersResponse { results: t.set(&req.parameter) }),
                r = set_atomically.select_next_some() => answer!(r, self.set_atomically,
                    "set_parameters_atomically",
                    |req| SetParametersAtomicallyResponse { result: t.set_atomically(&req.parameter) }),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::MonitorParams;

    fn table() -> ParameterTable {
        ParameterTable::new(&crate::ros::params::declared_parameters(
            &MonitorParams::default(),
        ))
    }

    #[test]
    fn every_declared_parameter_is_described_read_only_with_its_meaning() {
        let params = crate::ros::params::declared_parameters(&MonitorParams::default());
        let t = ParameterTable::new(&params);
        let names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
        let described = t.describe(&names);
        assert_eq!(described.len(), PARAMETERS.len());
        for (d, p) in described.iter().zip(&params) {
            assert_eq!(d.name, p.name);
            assert!(d.read_only, "{}", d.name);
            assert!(!d.description.is_empty(), "{} has no description", d.name);
            assert_ne!(d.r#type, raw::ParameterType::NOT_SET, "{}", d.name);
            assert_eq!(d.r#type, ParameterValue::to_parameter_type_raw(&p.value));
        }
        let d = |name: &str| described.iter().find(|d| d.name == name).expect(name);
        let stale = d("stale_timeout_s");
        assert_eq!(stale.r#type, raw::ParameterType::DOUBLE);
        assert_eq!(stale.floating_point_range.len(), 1);
        assert!(stale.additional_constraints.contains("> 0"));
        let unit = d("speed_unit");
        assert!(
            unit.additional_constraints.starts_with("one of: rpm, "),
            "{}",
            unit.additional_constraints
        );
        let modes = d("modes");
        assert_eq!(modes.integer_range.len(), 1);
        assert_eq!(modes.integer_range[0].from_value, 1);
        let unknown = &t.describe(&["no_such".to_string()])[0];
        assert_eq!(unknown.r#type, raw::ParameterType::NOT_SET);
    }

    #[test]
    fn list_follows_rclcpp_prefix_and_depth() {
        let mut params = crate::ros::params::declared_parameters(&MonitorParams::default());
        params.push(Parameter {
            name: "a.b.c".into(),
            value: ParameterValue::Boolean(true),
        });
        params.push(Parameter {
            name: "a.d".into(),
            value: ParameterValue::Boolean(true),
        });
        let t = ParameterTable::new(&params);
        let all = t.list(&[], 0);
        assert_eq!(all.names.len(), params.len());
        let top = t.list(&[], 1);
        assert_eq!(
            top.names.len(),
            PARAMETERS.len(),
            "no dotted names at depth 1"
        );
        // rclcpp counts the separator after the prefix as a level: depth 1 under "a"
        // lists nothing, depth 2 the names one level down.
        assert!(t.list(&["a".to_string()], 1).names.is_empty());
        let under = t.list(&["a".to_string()], 2);
        assert_eq!(under.names, ["a.d"]);
        assert_eq!(under.prefixes, ["a"]);
        let deeper = t.list(&["a".to_string()], 0);
        assert_eq!(deeper.names, ["a.b.c", "a.d"]);
        assert_eq!(deeper.prefixes, ["a.b", "a"]);
    }

    #[test]
    fn sets_succeed_only_to_the_current_value() {
        let t = table();
        let current = MonitorParams::default().stale_timeout_s;
        let p = |v: f64| raw::Parameter {
            name: "stale_timeout_s".into(),
            value: raw::ParameterValue::from(ParameterValue::Double(v)),
        };
        let r = t.set(&[p(current), p(current + 1.0)]);
        assert!(r[0].successful);
        assert!(!r[1].successful);
        assert!(r[1].reason.contains("read-only"), "{}", r[1].reason);
        assert!(!t.set_atomically(&[p(current), p(current + 1.0)]).successful);
        assert!(t.set_atomically(&[p(current)]).successful);
        let values = t.get(&["stale_timeout_s".into(), "nope".into()]);
        assert_eq!(values[0].ptype, raw::ParameterType::DOUBLE);
        assert_eq!(values[0].double_value, current);
        assert_eq!(values[1].ptype, raw::ParameterType::NOT_SET);
        assert_eq!(
            t.types(&["modes".into(), "nope".into()]),
            [raw::ParameterType::INTEGER, raw::ParameterType::NOT_SET]
        );
    }
}
