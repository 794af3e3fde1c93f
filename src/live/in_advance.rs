//! Certificates computed in advance: a fixed map's final polygon is known before the first
//! move, so its OPT is certified on a blocking thread while the game is played, once per map,
//! and the last move's reply does not wait for a tour search.

use super::LiveGames;
use crate::game::engine::{Game, GameSpec};
use crate::game::grid::Cell;
use crate::game::offline::{self, Certificate};
use std::sync::{Arc, OnceLock};

/// A certificate being computed in advance: empty until its blocking task has finished.
pub(super) type InAdvance = Arc<OnceLock<Certificate>>;

/// How many fixed maps' certificates [`LiveGames`] keeps (all are dropped when it is full,
/// so a server whose games use ever new maps stays bounded; a dropped map is certified again).
const CERTIFIED_MAPS_KEPT: usize = 256;

impl LiveGames {
    /// Starts certifying the final polygon of `game` on a blocking thread if it is fixed before
    /// the first move (a fixed map), so that the last move's reply does not wait for a tour
    /// search: on `maze-128-128-2` that search takes tens of milliseconds. Games on the same map
    /// share one certificate. `None` for games whose polygon the adversary builds as it goes.
    pub(super) fn certify_in_advance(&self, spec: &GameSpec, game: &Game) -> Option<InAdvance> {
        let key = format!("{} {}", spec.adversary, spec.params);
        let lock = || {
            self.certified_maps
                .lock()
                .unwrap_or_else(|e| e.into_inner())
        };
        if let Some(known) = lock().get(&key) {
            return Some(known.clone());
        }
        let polygon = game.final_polygon_in_advance()?;
        let mut maps = lock();
        if let Some(known) = maps.get(&key) {
            return Some(known.clone());
        }
        if maps.len() >= CERTIFIED_MAPS_KEPT {
            maps.clear();
        }
        let certificate = InAdvance::default();
        maps.insert(key, certificate.clone());
        drop(maps);
        let filled = certificate.clone();
        tokio::task::spawn_blocking(move || {
            // A failure leaves it empty: the game is then certified when it ends, which
            // reports the failure where it always was.
            if let Ok(c) = offline::certify_opt(&polygon, Cell::ORIGIN) {
                let _ = filled.set(c);
            }
        });
        Some(certificate)
    }
}
