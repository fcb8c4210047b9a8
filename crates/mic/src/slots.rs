//! The connection slots of one port: at most [`MAX_CONNECTIONS_PER_PORT`] connections, and at
//! the cap the one that has waited longest without its client ever saying anything makes room
//! for a newcomer.
//!
//! The robot protocol has no authentication. Refusing newcomers at the cap let 32 silent
//! connections from anyone keep the robot out for as long as they stayed open; a deadline on
//! the first message would break the robot, which may stay silent as long as it likes (its log
//! connection sends only after a turn). Only a connection that is waiting for its client and
//! has never heard from it may be closed: a robot's connection, once it has sent its first
//! `sentence_type`, command or log line, is never closed to make room (closing any idle one
//! would let 32 new connections kick the robot out while it speaks; the 2024 client exits when
//! its microphone or log socket goes away). A robot's connection that has not spoken yet is
//! closed only after every older silent one, and `--allow-peer` is the way to serve the robot
//! alone.

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use tokio::sync::Notify;

use crate::MAX_CONNECTIONS_PER_PORT;

/// The open connections of one port, by id; ids grow, so the smallest is the oldest.
#[derive(Debug)]
pub(crate) struct PortSlots {
    limit: usize,
    next_id: AtomicU64,
    open: Mutex<HashMap<u64, Entry>>,
}

#[derive(Debug)]
struct Entry {
    /// Whether the client has sent anything. One that has not is still waiting for its first
    /// message, since it has had nothing to work on.
    heard: bool,
    close: Arc<Notify>,
}

impl PortSlots {
    pub(crate) fn new() -> Arc<Self> {
        Self::with_limit(MAX_CONNECTIONS_PER_PORT)
    }

    pub(crate) fn with_limit(limit: usize) -> Arc<Self> {
        Arc::new(Self {
            limit,
            next_id: AtomicU64::new(0),
            open: Mutex::new(HashMap::new()),
        })
    }

    /// A slot for a new connection, closing at the cap the oldest connection that has never
    /// heard from its client; `None` when there is none such.
    pub(crate) fn admit(self: &Arc<Self>) -> Option<Slot> {
        let mut open = self.lock();
        if open.len() >= self.limit {
            let oldest_silent = open
                .iter()
                .filter(|(_, entry)| !entry.heard)
                .map(|(id, _)| *id)
                .min()?;
            if let Some(evicted) = open.remove(&oldest_silent) {
                // Stored if the connection is not waiting at this instant: it sees it next.
                evicted.close.notify_one();
            }
        }
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let close = Arc::new(Notify::new());
        let entry = Entry {
            heard: false,
            close: close.clone(),
        };
        open.insert(id, entry);
        Some(Slot {
            id,
            port: self.clone(),
            close,
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Entry>> {
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.lock().len()
    }
}

/// One connection's place on its port; dropping it frees the place.
#[derive(Debug)]
pub struct Slot {
    id: u64,
    port: Arc<PortSlots>,
    close: Arc<Notify>,
}

impl Slot {
    /// `read` (of the client's next message), the client then counted as heard from: `None`
    /// when the connection was closed to make room before the client said anything.
    pub(crate) async fn waiting_for_client<T>(&self, read: impl Future<Output = T>) -> Option<T> {
        if !self.port.lock().contains_key(&self.id) {
            return None;
        }
        let result = tokio::select! {
            biased;
            () = self.close.notified() => None,
            result = read => Some(result),
        };
        // Closed just as the message came: the connection is no longer counted, so it ends.
        match self.port.lock().get_mut(&self.id) {
            Some(entry) => {
                entry.heard = true;
                result
            }
            None => None,
        }
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.port.lock().remove(&self.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The client of `slot` says something; false if the connection was closed.
    async fn speaks(slot: &Slot) -> bool {
        slot.waiting_for_client(std::future::ready(()))
            .await
            .is_some()
    }

    async fn was_closed(slot: &Slot) -> bool {
        slot.waiting_for_client(std::future::pending::<()>())
            .await
            .is_none()
    }

    #[tokio::test]
    async fn at_the_cap_the_longest_silent_goes_and_those_heard_from_stay() {
        let port = PortSlots::with_limit(3);
        let a = port.admit().unwrap();
        let b = port.admit().unwrap();
        let c = port.admit().unwrap();
        // a has heard from its client: it is never closed. b, silent since before c, goes.
        assert!(speaks(&a).await);
        let d = port.admit().unwrap();
        assert_eq!(port.len(), 3);
        assert!(was_closed(&b).await);
        let e = port.admit().unwrap();
        assert!(was_closed(&c).await);
        // d heard from: e, silent, goes next.
        assert!(speaks(&d).await);
        let f = port.admit().unwrap();
        assert!(was_closed(&e).await);
        // Every connection heard from: a newcomer is refused and nobody is closed.
        assert!(speaks(&f).await);
        assert!(port.admit().is_none());
        assert_eq!(port.len(), 3);
        assert!(speaks(&a).await && speaks(&d).await && speaks(&f).await);
    }

    #[tokio::test]
    async fn a_waiting_connection_is_woken_to_close() {
        let port = PortSlots::with_limit(1);
        let waiting = port.admit().unwrap();
        let task = tokio::spawn(async move { was_closed(&waiting).await });
        tokio::task::yield_now().await;
        let newcomer = port.admit().unwrap();
        assert!(task.await.unwrap(), "the waiting connection ended");
        assert_eq!(port.len(), 1);
        drop(newcomer);
        assert_eq!(port.len(), 0);
    }
}
