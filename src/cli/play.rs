//! `play`: publish a bag over DDS with its recorded timing and QoS, like
//! `ros2 bag play`. DDS settings from the environment (`ROS_DOMAIN_ID`,
//! `ROS_AUTOMATIC_DISCOVERY_RANGE`), as for the node.

use std::collections::HashSet;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;

use crate::bag::PlayOptions;
use crate::ros::player::{self, PlayerOptions};
use crate::ros::DdsEnv;

#[derive(Debug, clap::Args)]
pub struct PlayArgs {
    /// Bag directory, .mcap or .db3 file.
    bag: PathBuf,
    /// Playback rate (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Start this many seconds after the bag start.
    #[arg(long, default_value_t = 0.0)]
    start_offset: f64,
    /// Restart from the offset after the last message, until interrupted.
    #[arg(long = "loop")]
    loop_playback: bool,
    /// Only these topics.
    #[arg(long, num_args = 1..)]
    topics: Vec<String>,
    /// Rename a topic: FROM:=TO (repeatable).
    #[arg(long, value_name = "FROM:=TO")]
    remap: Vec<String>,
    /// Wait up to this many seconds for a subscriber on every topic before playing.
    #[arg(long, default_value_t = 0.0)]
    wait_for_subscribers: f64,
    /// Publish the bag time on /clock (rosgraph_msgs/msg/Clock) at this rate, Hz,
    /// while playing, for nodes with use_sim_time (as `ros2 bag play --clock`;
    /// `--clock` alone = 40 Hz).
    #[arg(long, value_name = "HZ", num_args = 0..=1, default_missing_value = "40")]
    clock: Option<f64>,
    /// Sleep this many seconds before playing (as `ros2 bag play --delay`):
    /// time for late subscribers' discovery to complete.
    #[arg(long, default_value_t = 0.0)]
    delay: f64,
    /// Monitor parameters (as for `replay --params`): the topics named
    /// `…/shaft_speed` and `…/mesh_load` must declare the configured input types
    /// (`speed_topic_type`, `load_topic_type`; Float64 by default).
    #[arg(long)]
    params: Vec<PathBuf>,
    /// Override a monitor parameter: NAME:=VALUE (repeatable).
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    param: Vec<String>,
}

#[cfg(unix)]
async fn shutdown_signal() -> anyhow::Result<impl std::future::Future<Output = ()>> {
    use tokio::signal::unix::{signal, SignalKind};
    let mut term = signal(SignalKind::terminate()).context("installing the SIGTERM handler")?;
    let mut int = signal(SignalKind::interrupt()).context("installing the SIGINT handler")?;
    Ok(async move {
        tokio::select! {
            _ = term.recv() => {}
            _ = int.recv() => {}
        }
    })
}

#[cfg(not(unix))]
async fn shutdown_signal() -> anyhow::Result<impl std::future::Future<Output = ()>> {
    Ok(async {
        let _ = tokio::signal::ctrl_c().await;
    })
}

pub fn run(args: &PlayArgs) -> anyhow::Result<ExitCode> {
    let remaps = args
        .remap
        .iter()
        .map(|r| player::parse_remap(r))
        .collect::<Result<Vec<_>, _>>()?;
    if !(args.wait_for_subscribers.is_finite() && args.wait_for_subscribers >= 0.0) {
        anyhow::bail!(
            "--wait-for-subscribers must be >= 0 s, got {}",
            args.wait_for_subscribers
        );
    }
    if !(args.delay.is_finite() && args.delay >= 0.0) {
        anyhow::bail!("--delay must be >= 0 s, got {}", args.delay);
    }
    let monitor = super::replay::load_params(&args.params, &args.param)?;
    let inputs = vec![
        (
            crate::session::topics::SHAFT_SPEED.to_string(),
            monitor.speed_topic_type.as_str().to_string(),
            "speed_topic_type".to_string(),
        ),
        (
            crate::session::topics::MESH_LOAD.to_string(),
            monitor.load_topic_type.as_str().to_string(),
            "load_topic_type".to_string(),
        ),
    ];
    let options = PlayerOptions {
        inputs,
        play: PlayOptions {
            rate: args.rate,
            start_offset_s: args.start_offset,
            loop_playback: args.loop_playback,
            topics: (!args.topics.is_empty())
                .then(|| args.topics.iter().cloned().collect::<HashSet<_>>()),
        },
        remaps,
        wait_for_subscribers: Duration::from_secs_f64(args.wait_for_subscribers),
        delay: Duration::from_secs_f64(args.delay),
        clock_hz: args.clock,
        ..PlayerOptions::default()
    };
    let env = DdsEnv::from_env()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let summary = runtime.block_on(async {
        let shutdown = shutdown_signal().await?;
        player::play(&args.bag, env, &options, shutdown)
            .await
            .with_context(|| format!("playing {}", args.bag.display()))
    });
    runtime.shutdown_timeout(Duration::from_millis(300));
    let summary = summary?;
    for (from, to, ty) in &summary.topics {
        if from == to {
            eprintln!("played {from} [{ty}]");
        } else {
            eprintln!("played {from} as {to} [{ty}]");
        }
    }
    for note in &summary.notes {
        eprintln!("note: {note}");
    }
    if !summary.unmatched_topics.is_empty() {
        eprintln!(
            "note: no subscriber on {} when playback started",
            summary.unmatched_topics.join(", ")
        );
    }
    if args.clock.is_some() {
        eprintln!("{} /clock messages published", summary.clock_published);
    }
    eprintln!(
        "{} messages published in {} pass(es){}; latest {:.1} ms behind schedule",
        summary.published,
        summary.passes,
        if summary.interrupted {
            " (interrupted)"
        } else {
            ""
        },
        summary.max_lateness_ms
    );
    if let Some(e) = &summary.bag_error {
        eprintln!("error: the bag could only be read in part: {e}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
