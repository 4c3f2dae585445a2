//! `actor status`: queries a learner's `Status` RPC and prints it.

use anyhow::Context;
use common::proto::{Phase, StatusRequest};

/// Arguments of `actor status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// The learner's address, and its CA for TLS.
    #[command(flatten)]
    pub address: crate::worker::connection::LearnerAddress,
    /// Print JSON instead of a human-readable summary.
    #[arg(long)]
    pub json: bool,
}

/// Connects to the learner, calls `Status` and prints the reply.
pub fn run(args: StatusArgs) -> anyhow::Result<()> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let reply = runtime.block_on(async {
        let learner = &args.address.learner;
        let mut client = crate::worker::connection::connect(&args.address)
            .await
            .with_context(|| format!("cannot reach the learner at {learner}"))?;
        let reply = client
            .status(StatusRequest::default())
            .await
            .map_err(|status| {
                anyhow::anyhow!(
                    "the learner at {learner} answered {:?}: {}{}",
                    status.code(),
                    status.message(),
                    crate::worker::connection::plaintext_hint(&args.address, &status)
                )
            })?;
        anyhow::Ok(reply.into_inner())
    })?;
    let phase = Phase::try_from(reply.phase)
        .map(|p| p.as_str_name())
        .unwrap_or("PHASE_UNKNOWN");
    if args.json {
        let value = serde_json::json!({
            "version": reply.version,
            "uptime_s": reply.uptime_s,
            "phase": phase,
            "actors_registered": reply.actors_registered,
            "transitions_received": reply.transitions_received,
            "updates_done": reply.updates_done,
            "policy_version": reply.policy_version,
            "episodes_completed": reply.episodes_completed,
        });
        println!("{value}");
    } else {
        println!(
            "learner {} up {:.1} s, phase {phase}: {} actors, {} transitions, {} updates, policy v{}, {} episodes",
            reply.version,
            reply.uptime_s,
            reply.actors_registered,
            reply.transitions_received,
            reply.updates_done,
            reply.policy_version,
            reply.episodes_completed
        );
    }
    Ok(())
}
