//! The tournament spec and its validation.

use crate::game::driver::strategy_for;
use crate::game::engine::{Game, GameSpec};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::collections::HashSet;
use utoipa::ToSchema;

/// The most games one tournament may have.
pub const MAX_GAMES: usize = 10_000;
/// The default number of games the server plays at once for a tournament.
pub const DEFAULT_CONCURRENCY: u32 = 2;
/// The default time a handed-out game may go unmoved before it returns to the pool.
pub const DEFAULT_CLAIM_TIMEOUT_SECS: u64 = 60;
/// The longest claim timeout allowed: a week.
pub const MAX_CLAIM_TIMEOUT_SECS: u64 = 7 * 24 * 3600;
/// The default time a webhook has to answer one request, in milliseconds.
pub const DEFAULT_WEBHOOK_TIMEOUT_MS: u64 = 5_000;
/// The longest `webhook_timeout_ms` allowed (a claim must be renewed well within its lease).
pub const MAX_WEBHOOK_TIMEOUT_MS: u64 = 10_000;
/// The default number of attempts at one webhook request before the game is forfeit.
pub const DEFAULT_WEBHOOK_ATTEMPTS: u32 = 3;

/// `POST /v1/tournaments` body.
#[derive(Clone, Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TournamentSpec {
    /// A name for people.
    pub name: String,
    /// The entrants, each `name@version` once.
    pub entrants: Vec<Entrant>,
    /// The adversaries with fixed parameters every entrant plays.
    pub cells: Vec<Cell>,
    /// The seeds each cell is played with (default `[0]`).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::game::json_int::opt_vec_u64"
    )]
    pub seeds: Option<Vec<u64>>,
    /// The step limit of every grid game (default: the adversary's). Line and ray games end
    /// by their own rules and do not take it.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::game::json_int::opt_u64"
    )]
    pub max_steps: Option<u64>,
    /// How many of this tournament's games the server plays at once, 1 to 16 (default 2);
    /// all tournaments together get at most the instance's `--tournament-games-at-once`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::game::json_int::opt_u32"
    )]
    pub concurrency: Option<u32>,
    /// Seconds a handed-out game may go unmoved before it returns to the pool, 1 to 604800
    /// (a week; default 60).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::game::json_int::opt_u64"
    )]
    pub claim_timeout: Option<u64>,
    /// Milliseconds a webhook entrant has to answer one request, 1 to 10000 (default 5000).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::game::json_int::opt_u64"
    )]
    pub webhook_timeout_ms: Option<u64>,
    /// Attempts at one webhook request (the first and its retries) before the game is
    /// forfeit, 1 to 10 (default 3).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::game::json_int::opt_u32"
    )]
    pub webhook_attempts: Option<u32>,
}

/// An entrant.
#[derive(Clone, Debug, Deserialize, Serialize, ToSchema)]
#[serde(try_from = "EntrantFields")]
pub struct Entrant {
    /// The entrant's name.
    pub name: String,
    /// Its version.
    pub version: String,
    /// How it plays.
    #[serde(flatten)]
    pub kind: EntrantKind,
}

/// An entrant as sent: every field any kind has, and no other (serde's `flatten`, which the
/// tagged kind needs, cannot refuse unknown fields by itself).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EntrantFields {
    name: String,
    version: String,
    kind: String,
    strategy: Option<String>,
    url: Option<String>,
}

impl TryFrom<EntrantFields> for Entrant {
    type Error = String;

    fn try_from(f: EntrantFields) -> Result<Entrant, String> {
        let kind = match (f.kind.as_str(), f.strategy, f.url) {
            ("house", Some(strategy), None) => EntrantKind::House { strategy },
            ("pull", None, None) => EntrantKind::Pull,
            ("webhook", None, Some(url)) => EntrantKind::Webhook { url },
            ("house", _, _) => return Err("a house entrant has a `strategy` and no `url`".into()),
            ("pull", _, _) => return Err("a pull entrant has neither `strategy` nor `url`".into()),
            ("webhook", _, _) => {
                return Err("a webhook entrant has a `url` and no `strategy`".into());
            }
            (other, _, _) => {
                return Err(format!(
                    "`kind` must be house, pull or webhook, not {other:?}"
                ));
            }
        };
        Ok(Entrant {
            name: f.name,
            version: f.version,
            kind,
        })
    }
}

impl Entrant {
    /// `name@version`, the entrant's key.
    pub fn key(&self) -> String {
        format!("{}@{}", self.name, self.version)
    }
}

/// How an entrant plays.
#[derive(Clone, Debug, Deserialize, Serialize, ToSchema, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum EntrantKind {
    /// A reference strategy the server runs.
    House {
        /// Its name, as `lowerbound play` takes it.
        strategy: String,
    },
    /// The entrant asks for its games (`POST /v1/tournaments/{id}/next`).
    Pull,
    /// The server posts each observation to `url` and reads `{"seq": S, "moves": M}` back.
    Webhook {
        /// Where to post: an `http://` or `https://` URL (see the API guide for the
        /// certificates an `https://` endpoint may show).
        url: String,
    },
}

impl EntrantKind {
    /// `house` | `pull` | `webhook`.
    pub fn as_str(&self) -> &'static str {
        match self {
            EntrantKind::House { .. } => "house",
            EntrantKind::Pull => "pull",
            EntrantKind::Webhook { .. } => "webhook",
        }
    }
}

/// An adversary with fixed parameters.
#[derive(Clone, Debug, Deserialize, Serialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(as = TournamentCell)]
pub struct Cell {
    /// The adversary id.
    pub adversary: String,
    /// Its parameters (defaults are filled in when the tournament is created).
    #[serde(default)]
    #[schema(value_type = Object)]
    pub params: Value,
}

/// One game of the list: entrant, cell and seed by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    /// Index into the entrants.
    pub entrant: usize,
    /// Index into the cells.
    pub cell: usize,
    /// The seed.
    pub seed: u64,
}

/// `max_steps` for a game of `adversary` if it is a grid adversary, else none.
fn grid_step_limit(max_steps: Option<u64>, adversary: &str) -> Option<u64> {
    match crate::game::adversary::find(adversary)?.family {
        crate::game::Family::Grid => max_steps,
        _ => None,
    }
}

impl TournamentSpec {
    /// The step limit a game of `adversary` gets: `max_steps` for a grid adversary, none for
    /// the line and ray families, whose games are bounded by their own rules.
    pub fn max_steps_for(&self, adversary: &str) -> Option<u64> {
        grid_step_limit(self.max_steps, adversary)
    }

    /// Checks the spec and fills its defaults (seeds, concurrency, every cell's params).
    pub fn validate(mut self) -> Result<TournamentSpec, String> {
        if self.name.trim().is_empty() || self.name.chars().count() > 100 {
            return Err("`name` must be 1 to 100 characters, not all spaces".into());
        }
        if self.entrants.is_empty() {
            return Err("`entrants` must name at least one entrant".into());
        }
        if self.cells.is_empty() {
            return Err("`cells` must name at least one adversary".into());
        }
        let seeds = self.seeds.take().unwrap_or_else(|| vec![0]);
        if seeds.is_empty() {
            return Err("`seeds` must not be empty (leave it out for [0])".into());
        }
        if seeds.iter().collect::<HashSet<_>>().len() != seeds.len() {
            return Err("`seeds` must not repeat a seed".into());
        }
        self.seeds = Some(seeds);
        let step_limits = 1..=crate::game::engine::MAX_STEPS_LIMIT;
        if let Some(m) = self.max_steps
            && !step_limits.contains(&m)
        {
            return Err(format!(
                "`max_steps` must be 1 to {}, not {m}",
                step_limits.end()
            ));
        }
        let concurrency = self.concurrency.unwrap_or(DEFAULT_CONCURRENCY);
        if !(1..=16).contains(&concurrency) {
            return Err(format!("`concurrency` must be 1 to 16, not {concurrency}"));
        }
        self.concurrency = Some(concurrency);
        if let Some(t) = self.webhook_timeout_ms
            && !(1..=MAX_WEBHOOK_TIMEOUT_MS).contains(&t)
        {
            return Err(format!(
                "`webhook_timeout_ms` must be 1 to {MAX_WEBHOOK_TIMEOUT_MS}, not {t}"
            ));
        }
        if let Some(a) = self.webhook_attempts
            && !(1..=10).contains(&a)
        {
            return Err(format!("`webhook_attempts` must be 1 to 10, not {a}"));
        }
        if let Some(t) = self.claim_timeout
            && !(1..=MAX_CLAIM_TIMEOUT_SECS).contains(&t)
        {
            return Err(format!(
                "`claim_timeout` must be 1 to {MAX_CLAIM_TIMEOUT_SECS} seconds (a week), not {t}"
            ));
        }
        let total = self.entrants.len() * self.cells.len() * self.seeds().len();
        if total > MAX_GAMES {
            return Err(format!(
                "the tournament would have {total} games; at most {MAX_GAMES} are allowed"
            ));
        }
        let mut seen = HashSet::new();
        for e in &self.entrants {
            let valid = |s: &str| {
                !s.is_empty()
                    && s.len() <= 64
                    && s.chars()
                        .all(|c| c.is_ascii_alphanumeric() || "-_.+".contains(c))
            };
            if !valid(&e.name) || !valid(&e.version) {
                return Err(format!(
                    "entrant {:?}: `name` and `version` must be 1 to 64 of A-Z a-z 0-9 - _ . +",
                    e.key()
                ));
            }
            if !seen.insert(e.key()) {
                return Err(format!("entrant {:?} appears twice", e.key()));
            }
            if let EntrantKind::Webhook { url } = &e.kind {
                check_webhook_url(url).map_err(|err| format!("entrant {:?}: {err}", e.key()))?;
            }
        }
        let max_steps = self.max_steps;
        for (i, cell) in self.cells.iter_mut().enumerate() {
            let spec = GameSpec {
                adversary: cell.adversary.clone(),
                params: cell.params.clone(),
                seed: self.seeds.as_ref().map_or(0, |s| s[0]),
                max_steps: grid_step_limit(max_steps, &cell.adversary),
            };
            let (_, params) = Game::create(&spec).map_err(|e| format!("cells[{i}]: {e}"))?;
            cell.params = params;
        }
        for e in &self.entrants {
            let EntrantKind::House { strategy } = &e.kind else {
                continue;
            };
            for cell in &self.cells {
                let mut s = strategy_for(strategy, &cell.adversary, Some(0))
                    .map_err(|err| format!("entrant {:?}: {err}", e.key()))?;
                s.start(&json!({"adversary": cell.adversary, "params": cell.params}))
                    .map_err(|err| {
                        format!("entrant {:?} against {}: {err}", e.key(), cell.adversary)
                    })?;
            }
        }
        Ok(self)
    }

    /// The seeds (`[0]` unless given).
    pub fn seeds(&self) -> &[u64] {
        self.seeds.as_deref().unwrap_or(&[0])
    }

    /// The concurrency (2 unless given).
    pub fn concurrency(&self) -> u32 {
        self.concurrency.unwrap_or(DEFAULT_CONCURRENCY)
    }

    /// The claim timeout in milliseconds.
    pub fn claim_timeout_ms(&self) -> i64 {
        (self.claim_timeout.unwrap_or(DEFAULT_CLAIM_TIMEOUT_SECS) as i64).saturating_mul(1000)
    }

    /// The time a webhook has to answer one request.
    pub fn webhook_timeout(&self) -> std::time::Duration {
        std::time::Duration::from_millis(
            self.webhook_timeout_ms
                .unwrap_or(DEFAULT_WEBHOOK_TIMEOUT_MS),
        )
    }

    /// The attempts at one webhook request.
    pub fn webhook_attempts(&self) -> u32 {
        self.webhook_attempts.unwrap_or(DEFAULT_WEBHOOK_ATTEMPTS)
    }

    /// The game list: entrants x cells x seeds, in that order.
    pub fn slots(&self) -> Vec<Slot> {
        let mut out = Vec::new();
        for entrant in 0..self.entrants.len() {
            for cell in 0..self.cells.len() {
                for &seed in self.seeds() {
                    out.push(Slot {
                        entrant,
                        cell,
                        seed,
                    });
                }
            }
        }
        out
    }
}

/// A webhook URL must be absolute `http://` or `https://` (the URL parser itself refuses
/// those without a host). An `https://` endpoint's certificate is checked against the
/// server's platform store (on Linux the system bundle, or the PEM file `SSL_CERT_FILE`
/// names).
fn check_webhook_url(url: &str) -> Result<(), String> {
    let parsed =
        reqwest::Url::parse(url).map_err(|e| format!("`url` {url:?} is not a URL: {e}"))?;
    // A host is written in ASCII (an international name as punycode, `xn--...`), as the
    // document's pattern says.
    if !url.is_ascii() {
        return Err(format!(
            "`url` {url:?} is not ASCII: write an international host name as punycode (xn--...) \
             and percent-encode the rest"
        ));
    }
    match parsed.scheme() {
        "http" | "https" => Ok(()),
        other => Err(format!(
            "`url` {url:?} has scheme {other:?}; an http:// or https:// URL is accepted"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(v: Value) -> Result<TournamentSpec, String> {
        serde_json::from_value::<TournamentSpec>(v)
            .map_err(|e| e.to_string())?
            .validate()
    }

    #[test]
    fn defaults_and_game_list() {
        let s = spec(json!({"name": "t", "entrants": [
            {"name": "a", "version": "1", "kind": "house", "strategy": "dfs"},
            {"name": "b", "version": "1", "kind": "pull"}],
            "cells": [{"adversary": "grid/corridor-2@1", "params": {"q": 3}}]}))
        .unwrap();
        assert_eq!(s.seeds(), &[0]);
        assert_eq!(s.concurrency(), 2);
        assert_eq!(s.slots().len(), 2);
        assert!(!s.cells[0].params.as_object().unwrap().is_empty());
    }

    #[test]
    fn refuses_bad_specs() {
        let base = |entrants: Value, cells: Value| json!({"name": "t", "entrants": entrants, "cells": cells});
        let dfs = json!({"name": "a", "version": "1", "kind": "house", "strategy": "dfs"});
        let cell = json!([{"adversary": "grid/corridor-2@1", "params": {"q": 3}}]);
        assert!(
            spec(base(json!([dfs, dfs]), cell.clone()))
                .unwrap_err()
                .contains("twice")
        );
        let nope = json!({"name": "a", "version": "1", "kind": "house", "strategy": "nope"});
        assert!(spec(base(json!([nope]), cell.clone())).is_err());
        assert!(spec(base(json!([dfs]), json!([{"adversary": "grid/nope@1"}]))).is_err());
        assert!(
            spec(base(
                json!([dfs]),
                json!([{"adversary": "grid/corridor-2@1", "params": {"q": "x"}}])
            ))
            .is_err()
        );
        let mut c = base(json!([dfs]), cell.clone());
        c["concurrency"] = json!(17);
        assert!(spec(c).unwrap_err().contains("concurrency"));
        // The step limit is checked even when no cell is a grid game (which alone takes it).
        for bad in [0, crate::game::engine::MAX_STEPS_LIMIT + 1] {
            let mut c = base(
                json!([dfs]),
                json!([{"adversary": "rays/star@1", "params": {"model": "none"}}]),
            );
            c["max_steps"] = json!(bad);
            assert!(
                spec(c)
                    .unwrap_err()
                    .contains("`max_steps` must be 1 to 10000000")
            );
        }
        let hook =
            |url: &str| json!([{"name": "w", "version": "1", "kind": "webhook", "url": url}]);
        assert!(spec(base(hook("http://127.0.0.1:9/play"), cell.clone())).is_ok());
        assert!(spec(base(hook("https://example.invalid/play"), cell.clone())).is_ok());
        for (url, says) in [
            ("ftp://x/y", "an http:// or https:// URL is accepted"),
            ("https://", "not a URL"),
            ("http://", "not a URL"),
            ("not a url", "not a URL"),
        ] {
            let err = spec(base(hook(url), cell.clone())).unwrap_err();
            assert!(err.contains(says), "{url}: {err}");
        }
        let mut c = base(hook("http://127.0.0.1:9/"), cell.clone());
        c["webhook_timeout_ms"] = json!(0);
        assert!(spec(c).unwrap_err().contains("webhook_timeout_ms"));
        let mut c = base(hook("http://127.0.0.1:9/"), cell);
        c["webhook_attempts"] = json!(11);
        assert!(spec(c).unwrap_err().contains("webhook_attempts"));
    }
}
