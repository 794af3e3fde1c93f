//! The running games each client address has, counted so that one client cannot hold more
//! than its share. The count is the store's (the running games the address created, on any
//! instance), so a game ended anywhere gives its place back everywhere; a [`ClientSlot`] is a
//! creation in progress on this instance, counted beside the store's until its game is
//! stored, so that concurrent creations from one address cannot pass the limit together.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};

/// Creations in progress per client address, shared by the registry and its [`ClientSlot`]s.
pub(super) type ClientCounts = Arc<Mutex<HashMap<IpAddr, usize>>>;

/// One creation in progress counted against a client address; dropped once its game is
/// stored (from then on the store counts it) or refused.
#[derive(Debug)]
pub struct ClientSlot {
    pub(super) ip: IpAddr,
    pub(super) counts: ClientCounts,
}

impl Drop for ClientSlot {
    fn drop(&mut self) {
        let mut counts = self.counts.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = counts.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                counts.remove(&self.ip);
            }
        }
    }
}

/// A client already has as many running games as it may.
#[derive(Debug, thiserror::Error)]
#[error(
    "this address already has {running} running games, and {limit} is the most it may have: \
     end one before creating another (finish it, or resign it with POST /v1/games/{{id}}/resign and its \
     token; GET /v1/games?status=running lists this address's running games); a game with no \
     request for the server's idle timeout (--game-idle-timeout, 900 s by default) ends by \
     itself as abandoned"
)]
pub struct TooManyGames {
    /// The running games the address has (and creations in progress).
    pub running: u64,
    /// The limit.
    pub limit: usize,
}

/// Why a place for a new game could not be claimed.
#[derive(Debug, thiserror::Error)]
pub enum ClaimError {
    /// The address has as many running games as it may.
    #[error(transparent)]
    TooMany(#[from] TooManyGames),
    /// The store could not count them.
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
}
