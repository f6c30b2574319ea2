# Parameters of the geared_rotor_monitor node (ROS 2 params-file format).
# Use: geared_rotor_monitor node --ros-args --params-file config/monitor.params.yaml
# `/**` applies to the node in any namespace; a more specific block such as
# `/rig1/geared_rotor_monitor:` may follow it and wins where it repeats a key.
# All parameters are read-only at run time (ros2 param get/list/describe work;
# set is refused). `-p name:=value` on the command line overrides this file.
/**:
  ros__parameters:
    # Machine model YAML. Relative paths are resolved against this file's
    # directory, so this is config/double_helical_rig.yaml.
    model_file: double_helical_rig.yaml

    # Speed input on `shaft_speed`: std_msgs/msg/Float64 | sensor_msgs/msg/JointState
    speed_topic_type: std_msgs/msg/Float64
    # Unit of a Float64 speed: rpm | rad_per_s | hz (JointState velocity is always rad/s).
    speed_unit: rpm
    # JointState joint whose velocity is the input (reference) shaft speed.
    speed_joint: input_shaft

    # Load input on `mesh_load`:
    # std_msgs/msg/Float64 (N·m) | geometry_msgs/msg/WrenchStamped (torque.z, N·m)
    # | sensor_msgs/msg/JointState (effort of load_joint, N·m)
    load_topic_type: std_msgs/msg/Float64
    # JointState joint whose effort is the load.
    load_joint: input_shaft

    # QoS of both inputs: sensor_data (best effort; matches any publisher)
    # | reliable (matches reliable publishers only).
    input_qos: sensor_data
    # Keep last this many input samples in the readers (1 s at 1 kHz; rclcpp's
    # 5 or 10 overflow when the machine leaves the node unscheduled 10 ms).
    input_qos_depth: 1000

    # Recompute the modes when the speed moved this much, rpm.
    speed_deadband_rpm: 5.0
    # Recompute when the load moved this much, N·m.
    load_deadband_nm: 20.0
    # Never solve more often than this, Hz.
    max_recompute_rate_hz: 20.0
    # No input for this long: outputs go STALE, s.
    stale_timeout_s: 2.0
    # /diagnostics period when nothing changes (level changes go out at once), s.
    diagnostics_period_s: 1.0

    # WARN when the speed margin is below this × the API 684 required margin.
    warn_margin_factor: 1.5
    # ERROR when the speed margin is below this × the required margin.
    error_margin_factor: 1.0
    # Hysteresis of level changes, margin percentage points.
    hysteresis_percent: 1.0
    # A new level must hold this long before it is reported, s.
    min_dwell_s: 0.5

    # Severity: a crossing its order does not excite is reported (with the number)
    # but never alerted. Mesh orders: excited when the resonant dynamic mesh force
    # for the machine file's static transmission error reaches this × the gear set's
    # static mesh force at the rated load (K_v at rated load >= 1 + this).
    mesh_force_threshold: 0.05
    # Shaft 1x: excited when the unbalance response to API 684's analysis unbalance
    # reaches this × the eccentricity U/W (for a Jeffcott rotor: its AF; 2.5 is API
    # 684's AF below which no separation margin is required).
    unbalance_amplification_threshold: 2.5
    # Factor on the machine file's static transmission error (every gear set and
    # harmonic; default 1/h µm at harmonic h where the file gives none).
    transmission_error_scale: 1.0

    # Excitation orders to watch, by their names in the model; [""] = all.
    # (An empty list `[]` is what we mean, but rcl's params-file parser refuses
    # it; empty names are ignored, so [""] reads as no order named.)
    orders: [""]
    # Number of modes to report in modal_state.
    modes: 30
    # Input samples that may wait for the engine thread; every sample is
    # processed in order, the oldest is dropped (and counted in /diagnostics)
    # only when the engine falls this far behind.
    input_queue_depth: 10000

    # Inputs beyond these are absurd and rejected by the engine.
    max_speed_rpm: 100000.0
    max_load_nm: 1000000.0

    # hardware_id of every /diagnostics status.
    hardware_id: geared_rotor

    # Standard ROS parameter: use /clock time (e.g. with `ros2 bag play --clock`).
    use_sim_time: false

    # The node status is WARN while a rejected / dropped / undecodable counter
    # rose within this window; the counters themselves stay cumulative, s.
    input_warn_window_s: 10.0
    # Most critical_speed_margins messages per second of stamp time; 0 = one per
    # speed sample (a 100 Hz speed input then writes ~1 MB/s of margins on the
    # bundled rig). Alerts are never thinned. Replay honours it the same way.
    margins_rate_hz: 20.0
    # More than one writer feeding an input (a bag played on the rig's domain,
    # a second rig in the namespace): keep_first uses the first one's samples,
    # refuse uses none (the speed goes STALE). WARN naming them either way.
    multiple_publishers: keep_first
    # Live Foxglove WebSocket dashboard (open ws://HOST:PORT in the Foxglove app;
    # layout: config/foxglove_layout.json): -1 = none, 0 = any free port.
    dashboard_port: -1
    dashboard_host: "127.0.0.1"
