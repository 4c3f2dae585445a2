//! The environments the service holds: ids, the limit on how many are open, the idle reaper, the
//! turbulence box sources they share, and batch calls that lock several environments at once.
//!
//! Every environment sits behind its own mutex, so clients working on different environments never
//! wait for each other. A batch call locks its environments in id order (two overlapping batches
//! cannot deadlock), runs every check before touching any of them (a refused call changes nothing),
//! then does the work on all of them in parallel, on scoped threads (one per core, each taking a
//! contiguous share). Not on rayon's pool: work stealing could run a second environment's reset on
//! a thread that holds the box source's lock inside a nested parallel box load, and deadlock.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use common::env_config::EnvConfig;

use super::error::EnvServiceError;
use super::hosted::HostedEnv;
use crate::env::{MannSource, WindFarmEnv};
use crate::physics::dwm::DwmConfig;

/// One environment, shared between the calls that use it.
pub type SharedEnv = Arc<Mutex<HostedEnv>>;

/// How many environments may be open, and when an untouched one is closed.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Most environments open at once, all clients together.
    pub max_envs: usize,
    /// An environment no call used for this long is closed when room is needed.
    pub idle_close: Duration,
}

/// Where the turbulence boxes come from.
#[derive(Debug, Clone)]
pub struct BoxLibraries {
    /// Seed of the box libraries (as `actor episode --seed`).
    pub seed: u64,
    /// Folder caching generated boxes, memory-mapped afterwards.
    pub cache_dir: Option<PathBuf>,
}

/// The open environments.
#[derive(Debug)]
pub struct Registry {
    envs: Mutex<HashMap<u64, SharedEnv>>,
    next_id: Mutex<u64>,
    sources: Mutex<HashMap<[usize; 3], Arc<MannSource>>>,
    limits: Limits,
    boxes: BoxLibraries,
}

impl Registry {
    /// An empty registry.
    pub fn new(limits: Limits, boxes: BoxLibraries) -> Self {
        Self {
            envs: Mutex::new(HashMap::new()),
            next_id: Mutex::new(0),
            sources: Mutex::new(HashMap::new()),
            limits,
            boxes,
        }
    }

    /// The limits in force.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The box libraries' seed.
    pub fn library_seed(&self) -> u64 {
        self.boxes.seed
    }

    /// Environments open now.
    pub fn open(&self) -> usize {
        self.envs.lock().expect("registry lock").len()
    }

    /// Opens `count` environments of `config` (closing idle ones first if room is needed); returns
    /// their ids (from 1, never reused).
    pub fn create(&self, config: &EnvConfig, count: usize) -> Result<Vec<u64>, EnvServiceError> {
        let source = self.source(config.boxes.grid_points);
        let mut built = Vec::with_capacity(count);
        for _ in 0..count {
            let env = WindFarmEnv::new(config.clone(), DwmConfig::default(), source.clone())
                .map_err(|error| EnvServiceError::field("env_config_toml", format!("{error:#}")))?;
            built.push(env);
        }
        let mut envs = self.envs.lock().expect("registry lock");
        if envs.len() + count > self.limits.max_envs {
            self.close_idle(&mut envs);
        }
        if envs.len() + count > self.limits.max_envs {
            return Err(EnvServiceError::Capacity {
                asked: count,
                open: envs.len(),
                max: self.limits.max_envs,
            });
        }
        let mut next_id = self.next_id.lock().expect("id lock");
        let ids = built
            .into_iter()
            .map(|env| {
                *next_id += 1;
                envs.insert(
                    *next_id,
                    Arc::new(Mutex::new(HostedEnv::new(*next_id, env))),
                );
                *next_id
            })
            .collect();
        Ok(ids)
    }

    /// Closes `ids`; refuses the whole call (closing none) if one is not open.
    pub fn close(&self, ids: &[u64]) -> Result<usize, EnvServiceError> {
        let mut envs = self.envs.lock().expect("registry lock");
        if let Some(&env_id) = ids.iter().find(|id| !envs.contains_key(id)) {
            return Err(EnvServiceError::UnknownEnv { env_id });
        }
        Ok(ids.iter().filter(|id| envs.remove(id).is_some()).count())
    }

    /// Runs `work` on each environment of `ids` (distinct, checked by the caller), in parallel,
    /// after `check` passed for every one of them; `work` gets what `check` made of its environment.
    /// Results come in the order of `ids`.
    pub fn batch<C: Send, T: Send>(
        &self,
        ids: &[u64],
        check: impl Fn(&HostedEnv, usize) -> Result<C, EnvServiceError>,
        work: impl Fn(&mut HostedEnv, C) -> Result<T, EnvServiceError> + Sync,
    ) -> Result<Vec<T>, EnvServiceError> {
        let shared = self.lookup(ids)?;
        let mut order: Vec<usize> = (0..ids.len()).collect();
        order.sort_unstable_by_key(|&i| ids[i]);
        let mut guards: Vec<(usize, MutexGuard<'_, HostedEnv>)> = Vec::with_capacity(ids.len());
        for &i in &order {
            let guard = shared[i].lock().map_err(|_| EnvServiceError::Simulation {
                env_id: ids[i],
                message: "an earlier call panicked inside this environment; close it".into(),
            })?;
            guards.push((i, guard));
        }
        guards.sort_unstable_by_key(|(i, _)| *i);
        let checked = guards
            .iter()
            .map(|(i, guard)| check(guard, *i))
            .collect::<Result<Vec<C>, _>>()?;
        let mut jobs: Vec<(&mut HostedEnv, C)> = guards
            .iter_mut()
            .map(|(_, guard)| &mut **guard)
            .zip(checked)
            .collect();
        jobs.iter_mut().for_each(|(env, _)| env.touch());
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(jobs.len());
        if threads <= 1 {
            return jobs
                .into_iter()
                .map(|(env, checked)| work(env, checked))
                .collect();
        }
        let share = jobs.len().div_ceil(threads);
        let mut shares = Vec::with_capacity(threads);
        while !jobs.is_empty() {
            let rest = jobs.split_off(share.min(jobs.len()));
            shares.push(std::mem::replace(&mut jobs, rest));
        }
        let work = &work;
        let results: Vec<Vec<Result<T, EnvServiceError>>> = std::thread::scope(|scope| {
            let handles: Vec<_> = shares
                .into_iter()
                .map(|share| {
                    scope.spawn(move || {
                        share
                            .into_iter()
                            .map(|(env, checked)| work(env, checked))
                            .collect()
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("an environment thread panicked"))
                .collect()
        });
        results.into_iter().flatten().collect()
    }

    /// The environments of `ids`; NOT_FOUND names the first that is not open.
    fn lookup(&self, ids: &[u64]) -> Result<Vec<SharedEnv>, EnvServiceError> {
        let envs = self.envs.lock().expect("registry lock");
        ids.iter()
            .map(|&env_id| {
                envs.get(&env_id)
                    .cloned()
                    .ok_or(EnvServiceError::UnknownEnv { env_id })
            })
            .collect()
    }

    /// Closes environments idle past the limit (those in use right now are kept).
    fn close_idle(&self, envs: &mut HashMap<u64, SharedEnv>) {
        envs.retain(|id, env| match env.try_lock() {
            Ok(hosted) if hosted.last_used().elapsed() > self.limits.idle_close => {
                tracing::info!(env_id = id, "closing an idle environment");
                false
            }
            _ => true,
        });
    }

    /// The box source for boxes of `grid_points`, shared by every environment using that size.
    fn source(&self, grid_points: [usize; 3]) -> Arc<MannSource> {
        let mut sources = self.sources.lock().expect("source lock");
        sources
            .entry(grid_points)
            .or_insert_with(|| {
                Arc::new(MannSource::new(
                    self.boxes.seed,
                    grid_points,
                    self.boxes.cache_dir.clone(),
                ))
            })
            .clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn registry(max_envs: usize, idle_close: Duration) -> Registry {
        Registry::new(
            Limits {
                max_envs,
                idle_close,
            },
            BoxLibraries {
                seed: 1,
                cache_dir: None,
            },
        )
    }

    #[test]
    fn ids_are_new_and_the_limit_holds() {
        let r = registry(3, Duration::from_secs(600));
        let config = EnvConfig::default();
        assert_eq!(r.create(&config, 2).unwrap(), vec![1, 2]);
        let full = r.create(&config, 2).unwrap_err();
        assert!(
            matches!(
                full,
                EnvServiceError::Capacity {
                    open: 2,
                    max: 3,
                    ..
                }
            ),
            "{full}"
        );
        r.close(&[1]).unwrap();
        assert_eq!(
            r.create(&config, 2).unwrap(),
            vec![3, 4],
            "ids are never reused"
        );
    }

    #[test]
    fn idle_environments_make_room() {
        let r = registry(2, Duration::ZERO);
        let config = EnvConfig::default();
        r.create(&config, 2).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(r.create(&config, 1).unwrap(), vec![3]);
        assert_eq!(r.open(), 1, "both idle environments were closed");
    }

    #[test]
    fn closing_an_unknown_id_closes_nothing() {
        let r = registry(4, Duration::from_secs(600));
        r.create(&EnvConfig::default(), 2).unwrap();
        let error = r.close(&[1, 9]).unwrap_err();
        assert!(matches!(error, EnvServiceError::UnknownEnv { env_id: 9 }));
        assert_eq!(r.open(), 2);
    }

    #[test]
    fn a_failed_check_runs_no_work() {
        let r = registry(4, Duration::from_secs(600));
        let ids = r.create(&EnvConfig::default(), 3).unwrap();
        let worked = std::sync::atomic::AtomicUsize::new(0);
        let refused = r.batch(
            &ids,
            |hosted, i| {
                if i == 2 {
                    hosted.check_can_step()
                } else {
                    Ok(())
                }
            },
            |_, ()| {
                worked.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                Ok(())
            },
        );
        assert!(matches!(
            refused,
            Err(EnvServiceError::NotInEpisode { env_id: 3 })
        ));
        assert_eq!(worked.into_inner(), 0);
        let results = r.batch(&[3, 1], |_, i| Ok(i), |_, i| Ok(i * 10)).unwrap();
        assert_eq!(results, vec![0, 10], "results follow the order of the ids");
        assert!(matches!(
            r.batch(&[1, 7], |_, _| Ok(()), |_, ()| Ok(())),
            Err(EnvServiceError::UnknownEnv { env_id: 7 })
        ));
    }
}
