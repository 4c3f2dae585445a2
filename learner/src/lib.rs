//! The learner: the training service that actors and external simulators feed.
//!
//! Three rooms and a bench:
//!
//! * [`service`]: the gRPC side: handlers, task board with leases, actor registry, weight
//!   broadcast, rate limiter, counters and the server.
//! * [`trainer`]: the training side: orchestrator of the phases, SAC, behaviour cloning, replay
//!   buffer, checkpoints.
//! * [`run`]: a run as a person starts it: configuration, run folder, `learner train`, local
//!   actors, figures.
//! * [`study`]: `learner study`: every pretraining level × seed as a run, locally or as cluster
//!   jobs.
//! * [`report`]: `learner report`: summary, report and figures from stored results.
//! * [`bench`]: throughput measurements behind `learner bench`.
//!
//! The runtime (phases, leases, rate limiter, snapshots) is described in `docs/runtime.md`.

pub mod bench;
pub mod report;
pub mod run;
pub mod service;
pub mod study;
pub mod trainer;
