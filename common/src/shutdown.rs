//! Stopping a process cleanly: one [`Shutdown`] per process that every long-running part listens
//! to, the stop signals that raise it, and the signals a process sends to its children.
//!
//! A [`Shutdown`] is a `tokio::sync::watch` flag that only ever goes from "running" to "stop
//! requested". Async code awaits [`Shutdown::requested`] (in a `select!` beside its real work);
//! blocking code (the learner's orchestrator, an actor's environment threads) asks
//! [`Shutdown::is_requested`] between units of work, which costs one atomic load. Completion is the
//! other half: whoever starts a part waits for it to return (its join handle, its child process)
//! before the process exits, so a requested stop is a finished stop.
//!
//! [`StopSignals`] turns SIGTERM and SIGINT (Ctrl-C) into a request. Install it first thing in
//! `main`: a signal that arrives before the handler exists still kills the process the hard way.

use std::sync::Arc;

use tokio::sync::watch;

/// A process-wide "please stop" flag; clones share it.
#[derive(Debug, Clone)]
pub struct Shutdown {
    sender: Arc<watch::Sender<bool>>,
    receiver: watch::Receiver<bool>,
}

impl Default for Shutdown {
    fn default() -> Self {
        Self::new()
    }
}

impl Shutdown {
    /// A flag that is not raised yet.
    pub fn new() -> Self {
        let (sender, receiver) = watch::channel(false);
        Self {
            sender: Arc::new(sender),
            receiver,
        }
    }

    /// Raises the flag (idempotent); every listener learns it.
    pub fn request(&self) {
        self.sender.send_replace(true);
    }

    /// Whether a stop was requested (non-blocking, for blocking code).
    pub fn is_requested(&self) -> bool {
        *self.receiver.borrow()
    }

    /// Resolves once a stop is requested (at once if it already was).
    pub async fn requested(&self) {
        let mut receiver = self.receiver.clone();
        // The sender lives as long as `self`, so waiting can only end by the flag rising.
        let _ = receiver.wait_for(|raised| *raised).await;
    }
}

/// The signals a process asks another to stop with, or kills it with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGTERM: stop cleanly (what Kubernetes, Slurm and compose send).
    Terminate,
    /// SIGINT: stop cleanly (Ctrl-C).
    Interrupt,
    /// SIGKILL: stop at once, no clean-up possible.
    Kill,
}

impl Signal {
    fn number(self) -> libc::c_int {
        match self {
            Signal::Terminate => libc::SIGTERM,
            Signal::Interrupt => libc::SIGINT,
            Signal::Kill => libc::SIGKILL,
        }
    }
}

/// Sends `signal` to process `pid`. The caller must still own `pid` (a child it has not reaped), or
/// the number may name an unrelated process.
pub fn send_signal(pid: u32, signal: Signal) -> std::io::Result<()> {
    let pid = to_pid(pid)?;
    // SAFETY: kill(2) takes plain integers and touches no memory of this process.
    os_result(unsafe { libc::kill(pid, signal.number()) })
}

/// Sends `signal` to every process of process group `pgid`.
pub fn send_signal_to_group(pgid: u32, signal: Signal) -> std::io::Result<()> {
    let pgid = to_pid(pgid)?;
    // SAFETY: killpg(2) takes plain integers and touches no memory of this process.
    os_result(unsafe { libc::killpg(pgid, signal.number()) })
}

/// For a child process, between fork and exec (`pre_exec`): asks the kernel for SIGTERM when
/// the thread that forked it ends (as a rule its parent process dying, by a signal or an OOM kill
/// too), and fails, so that the child ends before exec, if its parent `parent` is gone already.
/// Uses only async-signal-safe calls. Outside Linux it does nothing.
pub fn terminate_with_parent(parent: u32) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: prctl(2) with PR_SET_PDEATHSIG takes a signal number and touches no memory.
        os_result(unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) })?;
        // SAFETY: getppid(2) has no arguments and cannot fail.
        if i64::from(unsafe { libc::getppid() }) != i64::from(parent) {
            return Err(std::io::Error::other("the parent process is gone"));
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = parent;
    Ok(())
}

fn to_pid(id: u32) -> std::io::Result<libc::pid_t> {
    libc::pid_t::try_from(id).map_err(|_| std::io::ErrorKind::InvalidInput.into())
}

/// A libc return code as a result (`-1` and `errno` on failure).
fn os_result(code: libc::c_int) -> std::io::Result<()> {
    if code == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Whether any process of group `pgid` still exists (zombies not yet reaped included).
pub fn group_alive(pgid: u32) -> bool {
    let Ok(pgid) = to_pid(pgid) else {
        return false;
    };
    // SAFETY: signal 0 only checks that the group exists; nothing is delivered.
    unsafe { libc::killpg(pgid, 0) == 0 }
}

/// SIGTERM and SIGINT handlers, installed when this is built.
#[derive(Debug)]
pub struct StopSignals {
    terminate: tokio::signal::unix::Signal,
    interrupt: tokio::signal::unix::Signal,
}

impl StopSignals {
    /// Installs the handlers; from now on SIGTERM and SIGINT no longer kill the process. Must be
    /// called inside a tokio runtime.
    pub fn install() -> std::io::Result<Self> {
        use tokio::signal::unix::{signal, SignalKind};
        Ok(Self {
            terminate: signal(SignalKind::terminate())?,
            interrupt: signal(SignalKind::interrupt())?,
        })
    }

    /// Waits for the first stop signal and returns it.
    pub async fn recv(&mut self) -> Signal {
        tokio::select! {
            _ = self.terminate.recv() => Signal::Terminate,
            _ = self.interrupt.recv() => Signal::Interrupt,
        }
    }

    /// Raises `shutdown` at the first stop signal (spawn it as a task).
    pub async fn forward_to(mut self, shutdown: Shutdown) {
        let signal = self.recv().await;
        tracing::info!(?signal, "stop signal received; shutting down");
        shutdown.request();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn every_clone_sees_one_request_and_waiters_wake() {
        let shutdown = Shutdown::new();
        let listener = shutdown.clone();
        assert!(!listener.is_requested());
        let waiter = tokio::spawn(async move { listener.requested().await });
        tokio::task::yield_now().await;
        assert!(!waiter.is_finished());
        shutdown.request();
        tokio::time::timeout(std::time::Duration::from_secs(5), waiter)
            .await
            .expect("the waiter woke")
            .unwrap();
        assert!(shutdown.is_requested());
        // Waiting after the request returns at once.
        shutdown.clone().requested().await;
    }

    #[test]
    fn signalling_a_missing_process_is_an_error() {
        // Ids this large exceed every kernel's pid_max.
        let missing = i32::MAX as u32;
        assert!(!group_alive(missing));
        assert!(send_signal(missing, Signal::Terminate).is_err());
    }
}
