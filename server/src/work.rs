//! Bounded work: a pool of workers the size of the machine's cores, at most one running job
//! per client (a newer request from the same tab stops the older one), a time limit, and a
//! bounded queue, so that no sequence of requests can hold more than a bounded amount of CPU
//! or memory.

use crate::error::ApiError;
use std::collections::HashMap;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::Semaphore;

/// Clients remembered at once; past it, those whose work has finished are forgotten.
const MAX_CLIENTS: usize = 4096;

/// Why a job was told to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Stop {
    Running = 0,
    Superseded = 1,
    TimedOut = 2,
    Abandoned = 3,
    Finished = 4,
}

/// A running job's flag: the job polls it (the design's optimizer, every iteration).
#[derive(Debug)]
pub(crate) struct Ticket(AtomicU8);

impl Ticket {
    fn new() -> Self {
        Self(AtomicU8::new(Stop::Running as u8))
    }

    /// Whether the job should go on.
    pub(crate) fn go_on(&self) -> ControlFlow<()> {
        if self.0.load(Ordering::Relaxed) == Stop::Running as u8 { ControlFlow::Continue(()) } else { ControlFlow::Break(()) }
    }

    /// Asks the job to stop for `why`, unless it was already stopped or finished.
    fn stop(&self, why: Stop) {
        let _ = self.0.compare_exchange(Stop::Running as u8, why as u8, Ordering::Relaxed, Ordering::Relaxed);
    }

    fn reason(&self) -> u8 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Stops the job if the request's future is dropped (the client went away), unless disarmed.
struct AbandonOnDrop(Option<Arc<Ticket>>);

impl Drop for AbandonOnDrop {
    fn drop(&mut self) {
        if let Some(ticket) = &self.0 {
            ticket.stop(Stop::Abandoned);
        }
    }
}

/// Why a job stopped, as the API says it (`reason` a [`Stop`]; `seconds` the time limit).
fn stop_error(reason: u8, seconds: f64) -> ApiError {
    if reason == Stop::TimedOut as u8 { ApiError::TimedOut { seconds } } else { ApiError::Superseded }
}

/// A job let in: its ticket, its worker and its place in the queue.
struct Admission {
    ticket: Arc<Ticket>,
    slot: tokio::sync::OwnedSemaphorePermit,
    place: tokio::sync::OwnedSemaphorePermit,
}

/// The workers and the clients' running jobs.
#[derive(Debug)]
pub(crate) struct Pool {
    workers: usize,
    slots: Arc<Semaphore>,
    /// Requests waiting for a worker, at most `queue`.
    waiting: Arc<Semaphore>,
    clients: Mutex<HashMap<String, Arc<Ticket>>>,
    time_limit: Duration,
}

impl Pool {
    /// `workers` at once, `queue` more waiting, each job stopped after `time_limit`.
    pub(crate) fn new(workers: usize, queue: usize, time_limit: Duration) -> Self {
        let workers = workers.max(1);
        Self {
            workers,
            slots: Arc::new(Semaphore::new(workers)),
            waiting: Arc::new(Semaphore::new(workers + queue)),
            clients: Mutex::new(HashMap::new()),
            time_limit,
        }
    }

    /// Runs `job` on a worker for `client` (stopping that client's previous job), within the
    /// time limit. The job gets its ticket to poll; its own error comes back as it is.
    pub(crate) async fn run<T, F>(&self, client: Option<&str>, job: F) -> Result<T, ApiError>
    where
        T: Send + 'static,
        F: FnOnce(&Ticket) -> Result<T, ApiError> + Send + 'static,
    {
        let Admission { ticket, slot, place } = self.admit(client).await?;
        let _abandon = AbandonOnDrop(Some(ticket.clone()));
        let worker_ticket = ticket.clone();
        // The slot moves into the worker: it is free when the work has really ended, even if
        // the request was answered (timed out, abandoned) before.
        let handle = tokio::task::spawn_blocking(move || {
            let _slot = slot;
            let _place = place;
            let result = job(&worker_ticket);
            worker_ticket.stop(Stop::Finished);
            result
        });
        match tokio::time::timeout(self.time_limit, handle).await {
            Ok(Ok(result)) => match result {
                Err(_) if ticket.reason() != Stop::Finished as u8 => Err(self.stopped(&ticket)),
                other => other,
            },
            Ok(Err(join)) => Err(ApiError::Unprocessable(format!("the work failed: {join}"))),
            Err(_) => {
                ticket.stop(Stop::TimedOut);
                Err(self.stopped(&ticket))
            }
        }
    }

    /// Starts `job` on a worker for `client` and returns at once: for an answer streamed while
    /// the job runs. The job polls its ticket, stopped at the time limit or by the client's
    /// newer request; it ends itself when the stream's reader is gone. `job` gets the error
    /// that says why it was stopped, when it was.
    pub(crate) async fn spawn<F>(&self, client: Option<&str>, job: F) -> Result<(), ApiError>
    where
        F: FnOnce(&dyn Fn() -> Option<ApiError>) + Send + 'static,
    {
        let Admission { ticket, slot, place } = self.admit(client).await?;
        let watchdog = {
            let ticket = ticket.clone();
            let limit = self.time_limit;
            tokio::spawn(async move {
                tokio::time::sleep(limit).await;
                ticket.stop(Stop::TimedOut);
            })
        };
        let seconds = self.time_limit.as_secs_f64();
        tokio::task::spawn_blocking(move || {
            let _slot = slot;
            let _place = place;
            let why = || match ticket.go_on() {
                ControlFlow::Continue(()) => None,
                ControlFlow::Break(()) => Some(stop_error(ticket.reason(), seconds)),
            };
            job(&why);
            ticket.stop(Stop::Finished);
            watchdog.abort();
        });
        Ok(())
    }

    /// Registers `client`'s new job and waits for a worker: `Busy` when the queue is full or no
    /// worker frees up within the time limit.
    async fn admit(&self, client: Option<&str>) -> Result<Admission, ApiError> {
        let ticket = Arc::new(Ticket::new());
        if let Some(client) = client {
            self.register(client, &ticket);
        }
        let mut abandon = AbandonOnDrop(Some(ticket.clone()));
        let Ok(place) = self.waiting.clone().try_acquire_owned() else {
            return Err(ApiError::Busy { workers: self.workers });
        };
        let slot = tokio::time::timeout(self.time_limit, self.slots.clone().acquire_owned())
            .await
            .map_err(|_| ApiError::Busy { workers: self.workers })?
            .map_err(|_| ApiError::Busy { workers: self.workers })?;
        if ticket.go_on().is_break() {
            return Err(self.stopped(&ticket));
        }
        // Admitted: from here the caller decides what abandoning means.
        abandon.0 = None;
        Ok(Admission { ticket, slot, place })
    }

    fn stopped(&self, ticket: &Ticket) -> ApiError {
        stop_error(ticket.reason(), self.time_limit.as_secs_f64())
    }

    fn register(&self, client: &str, ticket: &Arc<Ticket>) {
        let mut clients = self.clients.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if clients.len() >= MAX_CLIENTS && !clients.contains_key(client) {
            clients.retain(|_, t| t.reason() == Stop::Running as u8);
            if clients.len() >= MAX_CLIENTS {
                clients.clear();
            }
        }
        if let Some(previous) = clients.insert(client.to_owned(), ticket.clone()) {
            previous.stop(Stop::Superseded);
        }
    }
}
