//! Command-line arguments in the ROS 2 convention: `[app args] --ros-args ... [--] [app args]`.
//!
//! Owns: splitting argv into ROS arguments and application arguments, and
//! parsing the ROS ones — remaps (`-r`/`--remap [node:]from:=to`, with the
//! special names `__ns`, `__node`/`__name`), parameters (`-p`/`--param
//! name:=value`, the value read as a YAML scalar or list as `rcl` does),
//! `--params-file FILE` (repeatable; later files win), `--log-level
//! [logger:=]LEVEL`, and the rosout/stdout switches `rcl` knows. Several
//! `--ros-args` sections are allowed; each ends at `--` or at the next
//! `--ros-args`. Unknown flags inside a ROS section are errors.
//!
//! Bounds: what it keeps is in proportion to the arguments (each read once); a
//! `-p` value is read within the YAML budget of [`crate::yaml`].
//!
//! Must not: read files or the environment. Pure; the files are read by the parent module, [`crate::params`].

use std::path::PathBuf;

use thiserror::Error;

use crate::yaml::{self, Value};

/// Value of a `-p name:=value` override, typed as `rcl` types YAML values.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// `true`/`false`. YAML 1.2 rules (`crate::yaml`): `yes`/`no`/`on`/`off`
    /// stay strings, unlike `rcl`'s YAML 1.1 reading; a quoted `"yes"`
    /// could not be told apart here, so no YAML 1.1 words are taken as bools.
    Bool(bool),
    /// Integer.
    Integer(i64),
    /// Floating point (`1.0`, `1e3`, `.inf`, `.nan`).
    Double(f64),
    /// Anything else.
    String(String),
    /// `[true, false]`.
    BoolArray(Vec<bool>),
    /// `[1, 2]`.
    IntegerArray(Vec<i64>),
    /// `[1.0, 2]` (integers mixed with doubles are promoted).
    DoubleArray(Vec<f64>),
    /// `[a, b]`; also `[]`, whose element type is unknown until used.
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The value as a params file or `-p` would write it: `abc`, `3`, `[1, 2]`.
    pub fn as_text(&self) -> String {
        fn list<T: std::fmt::Display>(v: &[T]) -> String {
            let items: Vec<String> = v.iter().map(T::to_string).collect();
            format!("[{}]", items.join(", "))
        }
        match self {
            ParamValue::Bool(v) => v.to_string(),
            ParamValue::Integer(v) => v.to_string(),
            ParamValue::Double(v) => v.to_string(),
            ParamValue::String(v) => format!("'{v}'"),
            ParamValue::BoolArray(v) => list(v),
            ParamValue::IntegerArray(v) => list(v),
            ParamValue::DoubleArray(v) => list(v),
            ParamValue::StringArray(v) => {
                let quoted: Vec<String> = v.iter().map(|s| format!("'{s}'")).collect();
                list(&quoted)
            }
        }
    }

    /// Short name of the type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool array",
            ParamValue::IntegerArray(_) => "integer array",
            ParamValue::DoubleArray(_) => "double array",
            ParamValue::StringArray(_) => "string array",
        }
    }
}

/// Why a YAML value is not a ROS parameter value.
#[derive(Debug, Error, PartialEq)]
pub enum ValueError {
    /// Not YAML at all.
    #[error("not a YAML value: {0}")]
    Yaml(String),
    /// A mapping, a null or a nested list.
    #[error("{0} is not a parameter value (scalars and flat lists only)")]
    Unsupported(&'static str),
    /// A list whose elements have different types.
    #[error("list elements must all have one type (found {0} and {1})")]
    MixedList(&'static str, &'static str),
}

/// Reads one YAML value as a parameter value (YAML 1.2 typing; see [`ParamValue::Bool`]).
pub fn param_value_from_yaml(value: &Value) -> Result<ParamValue, ValueError> {
    match value {
        Value::Seq(items) => list_from_yaml(items),
        other => scalar_from_yaml(other),
    }
}

/// Parses the text after `:=` of `-p name:=value`.
pub fn param_value_from_text(text: &str) -> Result<ParamValue, ValueError> {
    // An empty value is the empty string, as in rcl.
    if text.trim().is_empty() {
        return Ok(ParamValue::String(String::new()));
    }
    let value: Value = yaml::from_str(text).map_err(|e| ValueError::Yaml(e.to_string()))?;
    param_value_from_yaml(&value)
}

fn scalar_from_yaml(value: &Value) -> Result<ParamValue, ValueError> {
    match value {
        Value::Bool(b) => Ok(ParamValue::Bool(*b)),
        Value::Int(i) => match (i64::try_from(*i), u64::try_from(*i)) {
            (Ok(i), _) => Ok(ParamValue::Integer(i)),
            // Between i64 and u64 (2^63 and up): a double, as before.
            (_, Ok(u)) => Ok(ParamValue::Double(u as f64)),
            _ => Err(ValueError::Unsupported("an integer beyond 64 bits")),
        },
        Value::Float(f) => Ok(ParamValue::Double(*f)),
        Value::String(s) => Ok(ParamValue::String(s.clone())),
        Value::Null => Err(ValueError::Unsupported("null")),
        Value::Map(_) => Err(ValueError::Unsupported("a mapping")),
        Value::Seq(_) => Err(ValueError::Unsupported("a nested list")),
    }
}

fn list_from_yaml(items: &[Value]) -> Result<ParamValue, ValueError> {
    let scalars = items
        .iter()
        .map(scalar_from_yaml)
        .collect::<Result<Vec<_>, _>>()?;
    let Some(first) = scalars.first() else {
        return Ok(ParamValue::StringArray(Vec::new()));
    };
    let any_double = scalars.iter().any(|v| matches!(v, ParamValue::Double(_)));
    match first {
        ParamValue::Integer(_) | ParamValue::Double(_) if any_double => {
            let mut out = Vec::with_capacity(scalars.len());
            for v in &scalars {
                match v {
                    ParamValue::Integer(i) => out.push(*i as f64),
                    ParamValue::Double(f) => out.push(*f),
                    other => return Err(ValueError::MixedList("double", other.type_name())),
                }
            }
            Ok(ParamValue::DoubleArray(out))
        }
        ParamValue::Integer(_) => collect_list(&scalars, "integer", |v| match v {
            ParamValue::Integer(i) => Some(*i),
            _ => None,
        })
        .map(ParamValue::IntegerArray),
        ParamValue::Bool(_) => collect_list(&scalars, "bool", |v| match v {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        })
        .map(ParamValue::BoolArray),
        _ => collect_list(&scalars, "string", |v| match v {
            ParamValue::String(s) => Some(s.clone()),
            _ => None,
        })
        .map(ParamValue::StringArray),
    }
}

fn collect_list<T>(
    scalars: &[ParamValue],
    want: &'static str,
    pick: impl Fn(&ParamValue) -> Option<T>,
) -> Result<Vec<T>, ValueError> {
    scalars
        .iter()
        .map(|v| pick(v).ok_or(ValueError::MixedList(want, v.type_name())))
        .collect()
}

/// One `-r [node:]from:=to` rule (not `__ns`/`__node`, which are lifted into
/// [`RosArgs`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// `Some(node)` when the rule was written `node:from:=to`: it applies to
    /// that node only.
    pub node: Option<String>,
    /// Name to replace (relative names are resolved against the node namespace).
    pub from: String,
    /// Replacement.
    pub to: String,
}

/// Log severity from `--log-level`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    /// DEBUG.
    Debug,
    /// INFO.
    Info,
    /// WARN.
    Warn,
    /// ERROR.
    Error,
    /// FATAL.
    Fatal,
}

impl LogLevel {
    fn parse(text: &str) -> Option<LogLevel> {
        match text.to_ascii_lowercase().as_str() {
            "debug" => Some(LogLevel::Debug),
            "info" => Some(LogLevel::Info),
            "warn" | "warning" => Some(LogLevel::Warn),
            "error" => Some(LogLevel::Error),
            "fatal" => Some(LogLevel::Fatal),
            _ => None,
        }
    }

    /// The matching `tracing` filter directive.
    pub fn as_filter(self) -> &'static str {
        match self {
            LogLevel::Debug => "debug",
            LogLevel::Info => "info",
            LogLevel::Warn => "warn",
            LogLevel::Error | LogLevel::Fatal => "error",
        }
    }
}

/// Everything found in the `--ros-args` sections of a command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __ns:=/x` (last one wins), unvalidated.
    pub namespace: Option<String>,
    /// `-r __node:=name` / `__name` (last one wins), unvalidated.
    pub node_name: Option<String>,
    /// Other remap rules, in command-line order (the first match applies).
    pub remaps: Vec<Remap>,
    /// `-p name:=value`, in order (later wins).
    pub params: Vec<(String, ParamValue)>,
    /// `--params-file`, in order (later wins).
    pub params_files: Vec<PathBuf>,
    /// `--log-level LEVEL` or `--log-level <this node>:=LEVEL`.
    pub log_level: Option<LogLevel>,
    /// `--enable-rosout-logs` / `--disable-rosout-logs` (last wins).
    pub rosout_logs: Option<bool>,
    /// `--enable-stdout-logs` / `--disable-stdout-logs` (last wins).
    pub stdout_logs: Option<bool>,
    /// Arguments outside the ROS sections, in order.
    pub app_args: Vec<String>,
    /// Node-prefixed `__ns`/`__node` rules, applied by `RosArgs::for_node`.
    pub node_scoped: Vec<Remap>,
}

/// What is wrong with a command line.
#[derive(Debug, Error, PartialEq)]
pub enum ArgsError {
    /// A flag that needs a value was last.
    #[error("{flag} needs a value after it")]
    MissingValue {
        /// The flag.
        flag: String,
    },
    /// A flag `rcl` does not know (or this node does not support).
    #[error("unknown ROS argument '{0}' (known: -r/--remap, -p/--param, --params-file, --log-level, --enable/--disable-rosout-logs, --enable/--disable-stdout-logs, --)")]
    UnknownFlag(String),
    /// A remap rule without `:=` or with an empty side.
    #[error("remap rule '{0}' is not [node:]from:=to")]
    BadRemap(String),
    /// A parameter override without `:=` or with an empty name.
    #[error("parameter override '{0}' is not name:=value")]
    BadParam(String),
    /// The value of `-p` is not a parameter value.
    #[error("parameter override '{name}': {reason}")]
    BadParamValue {
        /// Parameter name.
        name: String,
        /// Why.
        reason: ValueError,
    },
    /// Unknown log level.
    #[error("log level '{0}' is not one of debug, info, warn, error, fatal")]
    BadLogLevel(String),
}

fn next_value<'a>(
    it: &mut impl Iterator<Item = &'a String>,
    flag: &str,
) -> Result<&'a String, ArgsError> {
    it.next().ok_or_else(|| ArgsError::MissingValue {
        flag: flag.to_string(),
    })
}

/// Splits a rule at `:=` into (left, right), both non-empty on the left.
fn split_assign(rule: &str) -> Option<(&str, &str)> {
    let (left, right) = rule.split_once(":=")?;
    if left.is_empty() {
        return None;
    }
    Some((left, right))
}

impl RosArgs {
    /// Parses argv (without the program name).
    pub fn parse<S: AsRef<str>>(argv: &[S]) -> Result<RosArgs, ArgsError> {
        let argv: Vec<String> = argv.iter().map(|s| s.as_ref().to_string()).collect();
        let mut out = RosArgs::default();
        let mut it = argv.iter();
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.app_args.push(arg.clone());
                continue;
            }
            match arg.as_str() {
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let rule = next_value(&mut it, arg)?;
                    out.add_remap(rule)?;
                }
                "-p" | "--param" => {
                    let rule = next_value(&mut it, arg)?;
                    let (name, value) =
                        split_assign(rule).ok_or_else(|| ArgsError::BadParam(rule.clone()))?;
                    let value = param_value_from_text(value).map_err(|reason| {
                        ArgsError::BadParamValue {
                            name: name.to_string(),
                            reason,
                        }
                    })?;
                    out.params.push((name.to_string(), value));
                }
                "--params-file" => {
                    let file = next_value(&mut it, arg)?;
                    out.params_files.push(PathBuf::from(file));
                }
                "--log-level" => {
                    let text = next_value(&mut it, arg)?;
                    // `logger:=level` sets one logger; this node has one, so
                    // the level is taken whatever logger is named.
                    let level_text = split_assign(text).map(|(_, l)| l).unwrap_or(text);
                    let level = LogLevel::parse(level_text)
                        .ok_or_else(|| ArgsError::BadLogLevel(text.clone()))?;
                    out.log_level = Some(level);
                }
                "--enable-rosout-logs" => out.rosout_logs = Some(true),
                "--disable-rosout-logs" => out.rosout_logs = Some(false),
                "--enable-stdout-logs" => out.stdout_logs = Some(true),
                "--disable-stdout-logs" => out.stdout_logs = Some(false),
                other => return Err(ArgsError::UnknownFlag(other.to_string())),
            }
        }
        Ok(out)
    }

    fn add_remap(&mut self, rule: &str) -> Result<(), ArgsError> {
        let bad = || ArgsError::BadRemap(rule.to_string());
        let (left, to) = split_assign(rule).ok_or_else(bad)?;
        if to.is_empty() {
            return Err(bad());
        }
        // Names never contain ':', so a ':' on the left separates a node prefix.
        let (node, from) = match left.split_once(':') {
            Some((node, from)) if !node.is_empty() && !from.is_empty() => {
                (Some(node.to_string()), from)
            }
            Some(_) => return Err(bad()),
            None => (None, left),
        };
        let remap = Remap {
            node,
            from: from.to_string(),
            to: to.to_string(),
        };
        match (remap.node.is_some(), from) {
            (true, "__ns" | "__node" | "__name") => self.node_scoped.push(remap),
            (false, "__ns") => self.namespace = Some(remap.to),
            (false, "__node" | "__name") => self.node_name = Some(remap.to),
            _ => self.remaps.push(remap),
        }
        Ok(())
    }

    /// Node name and namespace for a node whose default name is
    /// `default_name`: global `__node`/`__ns` rules, then rules prefixed with
    /// the default name (which are more specific and win).
    pub fn node_identity(&self, default_name: &str) -> (String, String) {
        let mut name = self
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let mut ns = self.namespace.clone().unwrap_or_else(|| "/".to_string());
        for rule in &self.node_scoped {
            if rule.node.as_deref() == Some(default_name) {
                match rule.from.as_str() {
                    "__ns" => ns = rule.to.clone(),
                    _ => name = rule.to.clone(),
                }
            }
        }
        if !ns.starts_with('/') {
            ns.insert(0, '/');
        }
        if ns.len() > 1 && ns.ends_with('/') {
            ns.pop();
        }
        (name, ns)
    }

    /// Resolves a topic name for the node `node_name` in `namespace` after
    /// the remap rules: the name and each rule's `from` are expanded to
    /// absolute names and the first rule whose `from` equals the name gives
    /// the result (expanded too). Returns an absolute name.
    pub fn resolve_topic(&self, name: &str, node_name: &str, namespace: &str) -> String {
        let target = expand_name(name, node_name, namespace);
        for rule in &self.remaps {
            if let Some(node) = &rule.node {
                if node != node_name {
                    continue;
                }
            }
            if expand_name(&rule.from, node_name, namespace) == target {
                return expand_name(&rule.to, node_name, namespace);
            }
        }
        target
    }
}

/// Expands a name to an absolute one: `/abs` stays, `~/x` goes under the
/// node, `rel` goes under the namespace.
pub fn expand_name(name: &str, node_name: &str, namespace: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        format!("{ns}/{node_name}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node_name}/{rest}")
    } else {
        format!("{ns}/{name}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<RosArgs, ArgsError> {
        RosArgs::parse(args)
    }

    #[test]
    fn empty_argv_is_defaults() {
        let a = parse(&[]).unwrap();
        assert_eq!(a, RosArgs::default());
        assert_eq!(
            a.node_identity("geared_rotor_monitor"),
            ("geared_rotor_monitor".to_string(), "/".to_string())
        );
    }

    #[test]
    fn namespace_node_name_and_topic_remaps() {
        let a = parse(&[
            "--ros-args",
            "-r",
            "__ns:=/rig1",
            "--remap",
            "__node:=mon",
            "-r",
            "shaft_speed:=speed_rpm",
            "-r",
            "/diagnostics:=/rig1/diag",
        ])
        .unwrap();
        let (name, ns) = a.node_identity("geared_rotor_monitor");
        assert_eq!((name.as_str(), ns.as_str()), ("mon", "/rig1"));
        assert_eq!(
            a.resolve_topic("shaft_speed", &name, &ns),
            "/rig1/speed_rpm"
        );
        assert_eq!(a.resolve_topic("mesh_load", &name, &ns), "/rig1/mesh_load");
        assert_eq!(a.resolve_topic("/diagnostics", &name, &ns), "/rig1/diag");
        // An absolute `from` matches the expanded relative name.
        let b = parse(&["--ros-args", "-r", "/rig1/mesh_load:=/torque"]).unwrap();
        assert_eq!(b.resolve_topic("mesh_load", "n", "/rig1"), "/torque");
        // First matching rule wins.
        let c = parse(&["--ros-args", "-r", "a:=b", "-r", "a:=c"]).unwrap();
        assert_eq!(c.resolve_topic("a", "n", "/"), "/b");
    }

    #[test]
    fn node_prefixed_rules_apply_only_to_that_node() {
        let a = parse(&[
            "--ros-args",
            "-r",
            "geared_rotor_monitor:__ns:=/rig2",
            "-r",
            "other:__ns:=/nope",
            "-r",
            "other:shaft_speed:=x",
            "-r",
            "geared_rotor_monitor:mesh_load:=torque",
            "-r",
            "__ns:=/global",
        ])
        .unwrap();
        let (name, ns) = a.node_identity("geared_rotor_monitor");
        assert_eq!(ns, "/rig2");
        assert_eq!(
            a.resolve_topic("shaft_speed", &name, &ns),
            "/rig2/shaft_speed"
        );
        assert_eq!(a.resolve_topic("mesh_load", &name, &ns), "/rig2/torque");
    }

    #[test]
    fn namespace_is_normalised() {
        let a = parse(&["--ros-args", "-r", "__ns:=rig3/"]).unwrap();
        assert_eq!(a.node_identity("n").1, "/rig3");
    }

    #[test]
    fn params_are_typed_like_rcl() {
        let a = parse(&[
            "--ros-args",
            "-p",
            "modes:=12",
            "-p",
            "stale_timeout_s:=2.5",
            "--param",
            "orders:=[mesh A 1x, input 1x]",
            "-p",
            "flag:=true",
            "-p",
            "speed_unit:=rpm",
            "-p",
            "empty:=",
            "-p",
            "mix:=[1, 2.5]",
            "-p",
            "ints:=[1, 2]",
            "-p",
            "none:=[]",
        ])
        .unwrap();
        assert_eq!(
            a.params,
            vec![
                ("modes".into(), ParamValue::Integer(12)),
                ("stale_timeout_s".into(), ParamValue::Double(2.5)),
                (
                    "orders".into(),
                    ParamValue::StringArray(vec!["mesh A 1x".into(), "input 1x".into()])
                ),
                ("flag".into(), ParamValue::Bool(true)),
                ("speed_unit".into(), ParamValue::String("rpm".into())),
                ("empty".into(), ParamValue::String(String::new())),
                ("mix".into(), ParamValue::DoubleArray(vec![1.0, 2.5])),
                ("ints".into(), ParamValue::IntegerArray(vec![1, 2])),
                ("none".into(), ParamValue::StringArray(vec![])),
            ]
        );
    }

    #[test]
    fn param_values_are_yaml_1_2_scalars() {
        let v = |t: &str| param_value_from_text(t).unwrap_or_else(|e| panic!("{t}: {e}"));
        assert_eq!(v("1"), ParamValue::Integer(1));
        assert_eq!(v("-0x10"), ParamValue::Integer(-16));
        assert_eq!(v("1.0"), ParamValue::Double(1.0));
        assert_eq!(v("1e3"), ParamValue::Double(1000.0));
        assert_eq!(v(".inf"), ParamValue::Double(f64::INFINITY));
        assert!(matches!(v(".nan"), ParamValue::Double(f) if f.is_nan()));
        assert_eq!(v("9223372036854775808"), ParamValue::Double(2f64.powi(63)));
        assert_eq!(v("True"), ParamValue::Bool(true));
        for s in ["yes", "off", "010", "1_000", "nan", "a b"] {
            assert_eq!(v(s), ParamValue::String(s.into()), "{s}");
        }
        assert_eq!(v("\"0.5\""), ParamValue::String("0.5".into()));
        assert_eq!(v("'1'"), ParamValue::String("1".into()));
        assert_eq!(v("[\"\"]"), ParamValue::StringArray(vec![String::new()]));
        assert_eq!(v("[true, false]"), ParamValue::BoolArray(vec![true, false]));
        assert_eq!(
            param_value_from_text("{a: 1}"),
            Err(ValueError::Unsupported("a mapping"))
        );
        assert_eq!(
            param_value_from_text("~"),
            Err(ValueError::Unsupported("null"))
        );
        assert_eq!(
            param_value_from_text("[1, [2]]"),
            Err(ValueError::Unsupported("a nested list"))
        );
        assert_eq!(
            param_value_from_text("[1, a]"),
            Err(ValueError::MixedList("integer", "string"))
        );
        let e = param_value_from_text("[1, 2").unwrap_err().to_string();
        assert!(
            e.starts_with("not a YAML value: ") && e.contains("line 1"),
            "{e}"
        );
    }

    #[test]
    fn files_log_level_and_switches() {
        let a = parse(&[
            "--ros-args",
            "--params-file",
            "a.yaml",
            "--params-file",
            "b.yaml",
            "--log-level",
            "WARN",
            "--disable-rosout-logs",
        ])
        .unwrap();
        assert_eq!(
            a.params_files,
            vec![PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(a.log_level, Some(LogLevel::Warn));
        assert_eq!(a.rosout_logs, Some(false));
        let b = parse(&["--ros-args", "--log-level", "geared_rotor_monitor:=debug"]).unwrap();
        assert_eq!(b.log_level, Some(LogLevel::Debug));
    }

    #[test]
    fn sections_and_app_args() {
        let a = parse(&[
            "x",
            "--ros-args",
            "-p",
            "modes:=3",
            "--",
            "y",
            "--ros-args",
            "-r",
            "__ns:=/n",
        ])
        .unwrap();
        assert_eq!(a.app_args, vec!["x".to_string(), "y".to_string()]);
        assert_eq!(a.params.len(), 1);
        assert_eq!(a.namespace.as_deref(), Some("/n"));
    }

    #[test]
    fn errors_are_specific() {
        assert_eq!(
            parse(&["--ros-args", "--bogus"]),
            Err(ArgsError::UnknownFlag("--bogus".into()))
        );
        assert_eq!(
            parse(&["--ros-args", "-r"]),
            Err(ArgsError::MissingValue { flag: "-r".into() })
        );
        assert_eq!(
            parse(&["--ros-args", "-r", "nothing"]),
            Err(ArgsError::BadRemap("nothing".into()))
        );
        assert_eq!(
            parse(&["--ros-args", "-r", "a:="]),
            Err(ArgsError::BadRemap("a:=".into()))
        );
        assert_eq!(
            parse(&["--ros-args", "-r", ":x:=y"]),
            Err(ArgsError::BadRemap(":x:=y".into()))
        );
        assert_eq!(
            parse(&["--ros-args", "-p", "noassign"]),
            Err(ArgsError::BadParam("noassign".into()))
        );
        assert!(matches!(
            parse(&["--ros-args", "-p", "x:={a: 1}"]),
            Err(ArgsError::BadParamValue { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "-p", "x:=[1, a]"]),
            Err(ArgsError::BadParamValue {
                reason: ValueError::MixedList("integer", "string"),
                ..
            })
        ));
        assert_eq!(
            parse(&["--ros-args", "--log-level", "loud"]),
            Err(ArgsError::BadLogLevel("loud".into()))
        );
        // The error text names the flag.
        let text = parse(&["--ros-args", "--bogus"]).unwrap_err().to_string();
        assert!(text.contains("--bogus"), "{text}");
    }

    #[test]
    fn expand_handles_tilde_and_root() {
        assert_eq!(expand_name("x", "n", "/"), "/x");
        assert_eq!(expand_name("~/x", "n", "/a"), "/a/n/x");
        assert_eq!(expand_name("/y", "n", "/a"), "/y");
    }
}
