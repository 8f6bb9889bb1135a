//! The background commit of the REPL's outputs: a command writes its bytes into the
//! exclusive temporary file itself (a refusal or a write error is its own), and hands the
//! [`Pending`] to one writer thread, which flushes it to disk, renames it over the target
//! and syncs the folder — in the order the commands came, as [`Pending::commit`] does it.
//!
//! * A later `:save` of the same target supersedes a queued one that has not started
//!   (latest wins): repeated saves never build a queue.
//! * A target with a commit queued or running was approved by that commit's own check, and
//!   what is there when the next commit of it runs is that commit's file (or, if it failed,
//!   the file it was allowed to replace): the next write of it needs no waiting and no
//!   `!`. The one writer commits them in order.
//! * A reader waits for every commit ([`Later::settle`]); a failure is kept until asked
//!   for ([`Later::failures`]), so it is said at the next command and at exit.

use super::{FileId, OutputError, Pending};
use std::collections::VecDeque;
use std::ffi::OsString;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

/// A target by identity: its folder (as a file on disk) and its name in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Target {
    pub(super) dir: FileId,
    pub(super) name: OsString,
}

/// What the writer thread and the commands share.
#[derive(Default)]
struct Queue {
    jobs: VecDeque<(Target, Pending)>,
    running: Option<Target>,
    failed: Vec<OutputError>,
    stop: bool,
    /// Tests hold the writer between queue and commit to change the target meanwhile.
    #[cfg(test)]
    held: bool,
}

type Shared = Arc<(Mutex<Queue>, Condvar)>;

/// The one background writer of a session, started at its first commit.
#[derive(Default)]
pub(super) struct Later {
    shared: Shared,
    thread: Mutex<Option<JoinHandle<()>>>,
}

impl std::fmt::Debug for Later {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Later").finish_non_exhaustive()
    }
}

fn lock(shared: &Shared) -> MutexGuard<'_, Queue> {
    // A commit never panics while holding the lock; a poisoned queue is still whole.
    shared.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Later {
    /// Before a new write of `target`: whether a commit of it is queued or running (its
    /// approval carries over). `supersede` drops a queued one that has not started (its
    /// temporary file goes with it).
    pub(super) fn claim(&self, target: &Target, supersede: bool) -> bool {
        let mut dropped = vec![];
        let inflight = {
            let mut q = lock(&self.shared);
            let running = q.running.as_ref() == Some(target);
            let queued = q.jobs.iter().any(|(t, _)| t == target);
            if supersede && queued {
                let jobs = std::mem::take(&mut q.jobs);
                let (gone, kept): (VecDeque<_>, VecDeque<_>) = jobs.into_iter().partition(|(t, _)| t == target);
                q.jobs = kept;
                dropped.extend(gone);
            }
            running || queued
        };
        // Dropped outside the lock: each removes its temporary file.
        drop(dropped);
        inflight
    }

    /// Queues `p` for the writer thread (started here the first time).
    pub(super) fn push(&self, target: Target, p: Pending) -> Result<(), OutputError> {
        let mut thread = self.thread.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if thread.is_none() {
            let shared = self.shared.clone();
            let spawned = std::thread::Builder::new().name("taskseq-writer".into()).spawn(move || work(&shared));
            // No thread to be had: the commit is made here, as the CLI makes it.
            match spawned {
                Ok(t) => *thread = Some(t),
                Err(_) => return p.commit(),
            }
        }
        lock(&self.shared).jobs.push_back((target, p));
        self.shared.1.notify_all();
        Ok(())
    }

    /// Waits until every queued commit is made (or has failed).
    pub(super) fn settle(&self) {
        let mut q = lock(&self.shared);
        while !q.jobs.is_empty() || q.running.is_some() {
            q = self.shared.1.wait(q).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }

    /// The commits that failed since the last call, oldest first.
    pub(super) fn failures(&self) -> Vec<OutputError> {
        std::mem::take(&mut lock(&self.shared).failed)
    }

    /// Keeps the writer from starting a commit until the guard is dropped.
    #[cfg(test)]
    pub(super) fn hold(&self) -> Hold {
        lock(&self.shared).held = true;
        Hold(self.shared.clone())
    }
}

#[cfg(test)]
pub(crate) struct Hold(Shared);

#[cfg(test)]
impl Drop for Hold {
    fn drop(&mut self) {
        lock(&self.0).held = false;
        self.0.1.notify_all();
    }
}

impl Drop for Later {
    /// Every queued commit is made before the session's writer goes.
    fn drop(&mut self) {
        self.settle();
        lock(&self.shared).stop = true;
        self.shared.1.notify_all();
        if let Some(t) = self.thread.get_mut().ok().and_then(Option::take) {
            let _ = t.join();
        }
    }
}

/// The writer thread: one commit at a time, in order.
fn work(shared: &Shared) {
    loop {
        let pending = {
            let mut q = lock(shared);
            loop {
                #[cfg(test)]
                let held = q.held;
                #[cfg(not(test))]
                let held = false;
                if !held && !q.jobs.is_empty() {
                    break;
                }
                if q.stop && q.jobs.is_empty() {
                    return;
                }
                q = shared.1.wait(q).unwrap_or_else(std::sync::PoisonError::into_inner);
            }
            let Some((target, pending)) = q.jobs.pop_front() else { continue };
            q.running = Some(target);
            pending
        };
        let result = pending.commit();
        let mut q = lock(shared);
        q.running = None;
        if let Err(e) = result {
            q.failed.push(e);
        }
        drop(q);
        shared.1.notify_all();
    }
}
