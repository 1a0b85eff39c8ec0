//! The `fdatasync` helper thread ([`Syncer`]): closed chunks reach the platter without the
//! writer thread waiting on the disk.

use std::fs::File;
use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

use crate::error::{RecordError, Result};

/// `fdatasync`s the record after chunks close, off the writer thread.
pub(super) struct Syncer {
    shared: Arc<(Mutex<SyncState>, Condvar)>,
    thread: Option<JoinHandle<()>>,
}

#[derive(Default)]
struct SyncState {
    requested: u64,
    done: u64,
    stop: bool,
    error: Option<String>,
}

impl Syncer {
    pub(super) fn start(path: &Path, file: Option<File>) -> Result<Syncer> {
        let shared = Arc::new((Mutex::new(SyncState::default()), Condvar::new()));
        let inner = shared.clone();
        let thread = std::thread::Builder::new()
            .name("rec-sync".into())
            .spawn(move || {
                let (lock, cv) = &*inner;
                loop {
                    let target = {
                        let Ok(mut st) = lock.lock() else { return };
                        while st.requested == st.done && !st.stop {
                            st = match cv.wait(st) {
                                Ok(st) => st,
                                Err(_) => return,
                            };
                        }
                        if st.requested == st.done && st.stop {
                            return;
                        }
                        st.requested
                    };
                    let result = file.as_ref().map(|f| f.sync_data());
                    let Ok(mut st) = lock.lock() else { return };
                    st.done = target;
                    if let Some(Err(e)) = result {
                        st.error.get_or_insert_with(|| e.to_string());
                    }
                }
            })
            .map_err(|e| RecordError::io(path, "starting the sync thread", e))?;
        Ok(Syncer {
            shared,
            thread: Some(thread),
        })
    }

    pub(super) fn request(&self) {
        let (lock, cv) = &*self.shared;
        if let Ok(mut st) = lock.lock() {
            st.requested += 1;
            cv.notify_one();
        }
    }

    pub(super) fn done(&self) -> u64 {
        self.shared.0.lock().map(|s| s.done).unwrap_or(0)
    }

    pub(super) fn stop(&mut self) {
        let (lock, cv) = &*self.shared;
        if let Ok(mut st) = lock.lock() {
            st.stop = true;
            cv.notify_one();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Syncer {
    fn drop(&mut self) {
        self.stop();
    }
}
