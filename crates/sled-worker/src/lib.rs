//! One lifecycle for every engine thread of the host and the mock rig
//! (receive, control, lockstep simulator, recorder, mock rig): a
//! [`Worker`] is started with a name and a body, asked to stop through a
//! flag, and joined, the same way for all of them.
//!
//! Why a flag and not a message: a stop request must always arrive and
//! never wait. A `Stop` sent down a bounded queue can find the queue full
//! (and the sender then waits on the very thread it is stopping), one sent
//! down a channel can be left unread behind other work; a flag is seen at
//! the worker's next look. The body looks at [`Stop::requested`] once per
//! iteration, and treats its input's producer being gone (a dropped
//! sender, an abandoned ring buffer) as a stop too: a join never waits on a
//! stop that was not delivered.
//!
//! A worker whose body panicked is reported by [`Worker::stop`] as
//! [`WorkerError::Panicked`] with the panic's text, once; dropping a worker
//! without `stop` (an error path) stops and joins it too.
//!
//! [`signal`]: the process's termination signals (Ctrl-C, `kill`) as a
//! stop flag, for the host (an operator abort) and the mock rig alike.
#![forbid(unsafe_code)]

pub mod signal;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

/// What can go wrong with a worker.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("starting the {name} thread: {cause}")]
    Start { name: String, cause: std::io::Error },
    #[error("the {name} thread panicked: {message}")]
    Panicked { name: String, message: String },
    #[error("installing the handler of the termination signals: {0}")]
    Signal(std::io::Error),
}

/// The worker's side of the stop request.
#[derive(Debug, Clone)]
pub struct Stop(Arc<AtomicBool>);

impl Stop {
    /// Whether the owner asked the worker to stop.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }

    /// The flag itself, for a body that hands it to a loop taking a stop
    /// flag (`sled_mock::runner::run`, `sled_can::player::play`).
    pub fn flag(&self) -> &AtomicBool {
        &self.0
    }
}

/// A named thread running one engine, with its stop request.
#[derive(Debug)]
pub struct Worker<T> {
    name: String,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<T>>,
}

impl<T: Send + 'static> Worker<T> {
    /// Starts `body` on a thread named `name`; the body gets its [`Stop`].
    pub fn spawn(
        name: impl Into<String>,
        body: impl FnOnce(Stop) -> T + Send + 'static,
    ) -> Result<Worker<T>, WorkerError> {
        let name = name.into();
        let stop = Arc::new(AtomicBool::new(false));
        let theirs = Stop(Arc::clone(&stop));
        let handle = std::thread::Builder::new()
            .name(name.clone())
            .spawn(move || body(theirs))
            .map_err(|cause| WorkerError::Start {
                name: name.clone(),
                cause,
            })?;
        Ok(Worker {
            name,
            stop,
            handle: Some(handle),
        })
    }
}

impl<T> Worker<T> {
    /// The thread's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Asks the worker to stop; returns at once.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Release);
    }

    /// Whether the body has returned.
    pub fn is_finished(&self) -> bool {
        self.handle.as_ref().is_none_or(JoinHandle::is_finished)
    }

    /// Asks the worker to stop and waits for what its body returns.
    pub fn stop(mut self) -> Result<T, WorkerError> {
        self.request_stop();
        self.join_inner()
    }

    /// Waits for the body to return without asking it to stop (a worker
    /// that ends on its own: its input is done).
    pub fn join(mut self) -> Result<T, WorkerError> {
        self.join_inner()
    }

    fn join_inner(&mut self) -> Result<T, WorkerError> {
        let name = self.name.clone();
        let Some(h) = self.handle.take() else {
            return Err(WorkerError::Panicked {
                name,
                message: "joined twice".into(),
            });
        };
        h.join().map_err(|payload| WorkerError::Panicked {
            name,
            message: payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into()),
        })
    }
}

impl<T> Drop for Worker<T> {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            self.stop.store(true, Ordering::Release);
            // The panic, if any, was printed by the panic hook when it
            // happened; an error path has its own error to report.
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::sync::mpsc;

    #[test]
    fn a_stop_request_ends_a_looping_worker_and_returns_its_result() {
        let (tx, rx) = mpsc::channel::<u32>();
        let w = Worker::spawn("test-loop", move |stop| {
            let mut n = 0u32;
            while !stop.requested() {
                // Blocks until the owner has seen it run at least once.
                if n == 0 {
                    tx.send(1).unwrap();
                }
                n += 1;
                std::thread::yield_now();
            }
            n
        })
        .unwrap();
        rx.recv().unwrap();
        assert!(w.stop().unwrap() >= 1);
    }

    #[test]
    fn a_dropped_producer_ends_a_worker_that_waits_on_its_input() {
        let (tx, rx) = mpsc::channel::<u32>();
        let w = Worker::spawn("test-input", move |stop| {
            let mut sum = 0;
            // The worker's loop: its input until the producer is gone.
            while !stop.requested() {
                match rx.recv() {
                    Ok(v) => sum += v,
                    Err(mpsc::RecvError) => break,
                }
            }
            sum
        })
        .unwrap();
        tx.send(2).unwrap();
        tx.send(3).unwrap();
        drop(tx);
        assert_eq!(w.join().unwrap(), 5);
    }

    #[test]
    fn a_panicking_worker_is_reported_with_its_name_and_message() {
        let w = Worker::spawn("test-panic", |_stop| -> u32 { panic!("the body failed") }).unwrap();
        let e = w.stop().unwrap_err();
        assert_eq!(
            e.to_string(),
            "the test-panic thread panicked: the body failed"
        );
    }

    #[test]
    fn dropping_a_worker_stops_and_joins_it() {
        let (tx, rx) = mpsc::channel::<()>();
        let w = Worker::spawn("test-drop", move |stop| {
            while !stop.requested() {
                std::thread::yield_now();
            }
            tx.send(()).unwrap();
        })
        .unwrap();
        drop(w);
        // The body ran to its end before the drop returned.
        assert_eq!(rx.try_recv(), Ok(()));
    }
}
