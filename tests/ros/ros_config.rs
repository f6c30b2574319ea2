//! The shipped params file and package files: `config/monitor.params.yaml`
//! sets every parameter the node has, each to a valid value (mostly the
//! defaults), and resolves `model_file` next to itself; `package.xml` is
//! format 3 with the ament_cargo build type and the message dependencies.

use std::path::Path;

use geared_rotor_monitor::params::{parse_params_text, MonitorParams, PARAMETERS};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn params_file_sets_every_parameter_validly() {
    let file = root().join("config/monitor.params.yaml");
    let text = std::fs::read_to_string(&file).expect("config/monitor.params.yaml");
    let set = parse_params_text(&file, &text, "/rig1/geared_rotor_monitor").expect("parses");
    let names: Vec<&str> = set.iter().map(|(n, _)| n.as_str()).collect();
    for name in PARAMETERS.iter().map(|p| p.name) {
        assert!(
            names.contains(&name),
            "{name} missing from config/monitor.params.yaml"
        );
    }
    assert_eq!(
        names.len(),
        PARAMETERS.len(),
        "unexpected extra keys: {names:?}"
    );
    let p = MonitorParams::load("/rig1/geared_rotor_monitor", &[file], &[]).expect("valid");
    assert_eq!(
        p.model_file,
        Some(root().join("config/double_helical_rig.yaml"))
    );
    let d = MonitorParams::default();
    assert_eq!(
        MonitorParams {
            model_file: None,
            ..p
        },
        d,
        "the shipped file documents the defaults"
    );
}

#[test]
fn package_xml_is_ament_cargo_format_3() {
    let text = std::fs::read_to_string(root().join("package.xml")).expect("package.xml");
    assert!(text.contains(r#"<package format="3">"#));
    assert!(text.contains("<name>geared_rotor_monitor</name>"));
    assert!(text.contains("<build_type>ament_cargo</build_type>"));
    for dep in [
        "std_msgs",
        "sensor_msgs",
        "geometry_msgs",
        "diagnostic_msgs",
        "builtin_interfaces",
    ] {
        assert!(text.contains(&format!("<depend>{dep}</depend>")), "{dep}");
    }
}
