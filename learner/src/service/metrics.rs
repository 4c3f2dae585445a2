//! The run's Prometheus metrics, read from the shared state at each scrape (`prometheus-client`;
//! served by [`crate::service::metrics_server`], listed in `docs/runtime.md`, "Metrics").
//!
//! Counters (`_total`) only rise during a run and match its `run finished:` line at the end; the
//! rates are computed over the scrapes of the last [`RATE_WINDOW`].

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeMetric};
use prometheus_client::metrics::counter::ConstCounter;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::metrics::MetricType;
use prometheus_client::registry::Registry;

use crate::service::state::SharedState;

/// The span over which the insert and update rates are measured.
pub const RATE_WINDOW: Duration = Duration::from_secs(60);

/// The content type of [`render`]'s text (Prometheus text format 0.0.4).
pub const CONTENT_TYPE: &str = prometheus_client::encoding::prometheus_text::CONTENT_TYPE;

/// One reading of the two counters behind the rates.
#[derive(Debug, Clone, Copy)]
struct Sample {
    at: Instant,
    env_steps: u64,
    updates: u64,
}

/// The metrics of one learner: its shared state plus the recent samples for the rates.
pub struct RunMetrics {
    state: Arc<SharedState>,
    samples: Mutex<VecDeque<Sample>>,
}

impl std::fmt::Debug for RunMetrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunMetrics")
            .field("run", &self.state.run.run_name)
            .finish_non_exhaustive()
    }
}

impl RunMetrics {
    /// Metrics of `state`.
    pub fn new(state: Arc<SharedState>) -> Self {
        Self {
            state,
            samples: Mutex::new(VecDeque::new()),
        }
    }

    /// Insert (env steps) and update rates per second over the samples of the last
    /// [`RATE_WINDOW`], this reading included (0 until two readings lie a second apart).
    fn rates(&self, now: Sample) -> (f64, f64) {
        let mut samples = self.samples.lock().unwrap_or_else(|e| e.into_inner());
        while samples
            .front()
            .is_some_and(|s| now.at.duration_since(s.at) > RATE_WINDOW)
        {
            samples.pop_front();
        }
        samples.push_back(now);
        let oldest = samples.front().copied().unwrap_or(now);
        let span = now.at.duration_since(oldest.at).as_secs_f64();
        if span < 1.0 {
            return (0.0, 0.0);
        }
        (
            (now.env_steps - oldest.env_steps) as f64 / span,
            (now.updates - oldest.updates) as f64 / span,
        )
    }
}

/// The phase gauge's help: the numbers of `windfarm.v1.Phase`.
const PHASE_HELP: &str = "run phase, the windfarm.v1.Phase number (1 idle, 2 demonstrations, 3 pretraining, 4 training, 5 evaluation, 6 finished)";

/// Writes one metric without labels.
fn encode_one(
    encoder: &mut DescriptorEncoder,
    (name, help, metric): (&str, &str, &dyn EncodeMetric),
) -> Result<(), std::fmt::Error> {
    metric.encode(encoder.encode_descriptor(name, help, None, metric.metric_type())?)
}

/// Writes a gauge with one sample per controller (label `controller`).
fn encode_per_controller(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    values: &[(&str, f64)],
) -> Result<(), std::fmt::Error> {
    let mut family = encoder.encode_descriptor(name, help, None, MetricType::Gauge)?;
    for (controller, value) in values {
        let labels = [("controller", *controller)];
        ConstGauge::new(*value).encode(family.encode_family(&labels)?)?;
    }
    Ok(())
}

impl Collector for RunMetrics {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let state = &self.state;
        let counters = &state.counters;
        let read = |c: &std::sync::atomic::AtomicU64| c.load(Ordering::Relaxed);
        let env_steps = state.env_steps();
        let updates = read(&counters.updates_done);
        let (insert_rate, update_rate) = self.rates(Sample {
            at: Instant::now(),
            env_steps,
            updates,
        });
        let totals = [
            (
                "windfarm_env_steps",
                "online environment steps committed (the rate limiter's inserts)",
                env_steps,
            ),
            ("windfarm_updates", "gradient updates done", updates),
            (
                "windfarm_transitions",
                "transitions committed (demonstrations and online steps)",
                read(&counters.transitions_received),
            ),
            (
                "windfarm_episodes",
                "episodes committed (every kind)",
                read(&counters.episodes_completed),
            ),
            (
                "windfarm_tasks_reissued",
                "tasks re-issued after their lease expired",
                read(&counters.tasks_reissued),
            ),
            (
                "windfarm_batches_rejected",
                "transition batches refused as malformed or out of place",
                read(&counters.batches_rejected),
            ),
        ];
        let levels = [
            (
                "windfarm_insert_rate_per_second",
                "online environment steps committed per second, last minute",
                insert_rate,
            ),
            (
                "windfarm_update_rate_per_second",
                "gradient updates per second, last minute",
                update_rate,
            ),
            (
                "windfarm_replay_size",
                "transitions in the replay buffer",
                read(&counters.replay_size) as f64,
            ),
            (
                "windfarm_staleness_mean",
                "mean policy staleness (versions) of the committed training transitions",
                counters.mean_staleness(),
            ),
            (
                "windfarm_actors_connected",
                "actors registered and not silent past their lease",
                read(&counters.actors_registered) as f64,
            ),
            (
                "windfarm_policy_version",
                "newest broadcast policy version",
                state.policy_version() as f64,
            ),
            (
                "windfarm_phase",
                PHASE_HELP,
                f64::from(counters.status().phase),
            ),
        ];
        for (name, help, value) in totals {
            encode_one(&mut encoder, (name, help, &ConstCounter::new(value)))?;
        }
        for (name, help, value) in levels {
            encode_one(&mut encoder, (name, help, &ConstGauge::new(value)))?;
        }
        let gains = counters.latest_gains();
        if !gains.is_empty() {
            let gain: Vec<(&str, f64)> = gains
                .iter()
                .map(|(c, g)| (c.as_str(), g.gain_pct))
                .collect();
            let step: Vec<(&str, f64)> = gains
                .iter()
                .map(|(c, g)| (c.as_str(), g.snapshot_step as f64))
                .collect();
            encode_per_controller(&mut encoder, "windfarm_evaluation_gain_percent", "mean gain % over the zero-yaw farm in the newest round that evaluated the controller", &gain)?;
            encode_per_controller(
                &mut encoder,
                "windfarm_evaluation_snapshot_step",
                "snapshot step of the newest round that evaluated the controller",
                &step,
            )?;
        }
        Ok(())
    }
}

/// A registry holding the metrics of `state`.
pub fn registry(state: Arc<SharedState>) -> Registry {
    let mut registry = Registry::default();
    registry.register_collector(Box::new(RunMetrics::new(state)));
    registry
}

/// The registry's metrics in the Prometheus text format.
pub fn render(registry: &Registry) -> Result<String, std::fmt::Error> {
    let mut text = String::new();
    prometheus_client::encoding::prometheus_text::encode(&mut text, registry)?;
    Ok(text)
}
