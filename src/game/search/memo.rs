//! Bounded, shared transposition tables: fixed-size open addressing split into shards behind
//! their own locks, so both cores can read and write at once. When the probe window of a key
//! is full, the entry holding the least information (the narrowest interval) is replaced, so
//! the table never grows beyond its budget and never forgets a settled position for an
//! unsettled one.

use super::board::Mask;
use std::sync::Mutex;

/// How many slots a key may occupy: its home slot and the next ones.
const PROBES: usize = 8;

/// What is known about `need(F, V, p)`, the least step count with which the adversary wins:
/// it lies in `(lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Interval {
    /// The adversary loses with `lo` steps (and fewer).
    pub lo: i32,
    /// The adversary wins with `hi` steps (and more).
    pub hi: i32,
}

/// No information.
pub const UNKNOWN: Interval = Interval {
    lo: i32::MIN,
    hi: i32::MAX,
};

/// What the memo knows about a robot node (F, V, p).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Entry {
    /// Where need(F, V, p) lies.
    pub need: Interval,
    /// Committing P = F at this node wins only with at least this many steps (a lower bound
    /// on the commit's exact need, `i32::MAX` when committing is illegal; an exact need `c`
    /// once computed is also folded into `need.hi`, so a node with `s >= commit_from` whose
    /// `need.hi` is larger must still evaluate the commit).
    pub commit_from: i32,
    /// The robot's move (a cell) that last refuted the adversary here, tried first on the next
    /// visit with other steps.
    pub refutation: Option<u32>,
}

/// Nothing known.
pub const UNKNOWN_ENTRY: Entry = Entry {
    need: UNKNOWN,
    commit_from: 0,
    refutation: None,
};

/// A slot: `[F, V, packed]`, packed = position + 1 (bits 0..8; 0 marks an empty slot), the
/// refutation cell + 1 (bits 8..16, 0 = none), lo (bits 16..32), hi (bits 32..48) and
/// commit_from (bits 48..64, 0 = nothing known) as `i16`. Plain integers, so that a table is allocated
/// zeroed and its pages are only touched when used.
type Slot = [u64; 3];

fn clamp16(v: i32) -> i16 {
    v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
}

fn widen(v: i16) -> i32 {
    match v {
        i16::MIN => i32::MIN,
        i16::MAX => i32::MAX,
        v => i32::from(v),
    }
}

fn pack(at: u32, refutation: u8, lo: i16, hi: i16, commit_from: i16) -> u64 {
    u64::from(at + 1)
        | u64::from(refutation) << 8
        | u64::from(lo as u16) << 16
        | u64::from(hi as u16) << 32
        | u64::from(commit_from as u16) << 48
}

fn slot_refutation(s: &Slot) -> u8 {
    (s[2] >> 8) as u8
}

fn slot_commit_from(s: &Slot) -> i16 {
    (s[2] >> 48) as u16 as i16
}

fn slot_at(s: &Slot) -> u32 {
    (s[2] & 0xff) as u32
}

fn slot_lo(s: &Slot) -> i16 {
    (s[2] >> 16) as u16 as i16
}

fn slot_hi(s: &Slot) -> i16 {
    (s[2] >> 32) as u16 as i16
}

/// The table of [`Interval`]s keyed by (F, V, p).
pub struct Memo {
    shards: Vec<Mutex<Vec<Slot>>>,
    shard_bits: u32,
    slots_per_shard: usize,
}

impl Memo {
    /// A table using about `bytes` bytes (at least one shard of `PROBES` slots).
    pub fn with_bytes(bytes: usize) -> Memo {
        let slot = std::mem::size_of::<Slot>();
        let total = (bytes / slot).max(PROBES * 64).next_power_of_two() / 2;
        let shard_bits = 6;
        let slots_per_shard = (total >> shard_bits).max(PROBES);
        Memo {
            shards: (0..1 << shard_bits)
                .map(|_| Mutex::new(vec![[0u64; 3]; slots_per_shard]))
                .collect(),
            shard_bits,
            slots_per_shard,
        }
    }

    /// The number of slots.
    pub fn capacity(&self) -> usize {
        self.shards.len() * self.slots_per_shard
    }

    fn home(&self, free: Mask, visited: Mask, at: u32) -> (usize, usize) {
        let mut h = free.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ visited.wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ u64::from(at + 7).wrapping_mul(0x1656_67B1_9E37_79F9);
        h ^= h >> 29;
        let shard = (h as usize) & ((1 << self.shard_bits) - 1);
        let slot = ((h >> self.shard_bits) as usize) % self.slots_per_shard;
        (shard, slot)
    }

    /// What is known about (F, V, p).
    pub fn get(&self, free: Mask, visited: Mask, at: u32) -> Entry {
        let (shard, home) = self.home(free, visited, at);
        let slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        for probe in 0..PROBES {
            let s = &slots[(home + probe) % self.slots_per_shard];
            if slot_at(s) == 0 {
                break;
            }
            if s[0] == free && s[1] == visited && slot_at(s) == at + 1 {
                return Entry {
                    need: Interval {
                        lo: widen(slot_lo(s)),
                        hi: widen(slot_hi(s)),
                    },
                    commit_from: widen(slot_commit_from(s)),
                    refutation: slot_refutation(s).checked_sub(1).map(u32::from),
                };
            }
        }
        UNKNOWN_ENTRY
    }

    /// Narrows what is known about (F, V, p) to its intersection with `known`.
    pub fn narrow(&self, free: Mask, visited: Mask, at: u32, known: Interval) {
        self.learn(free, visited, at, known, 0, None);
    }

    /// Narrows what is known about (F, V, p) to its intersection with `known`, raises its
    /// commit lower bound to `commit_from`, and records the robot's `refutation` if given.
    pub fn learn(
        &self,
        free: Mask,
        visited: Mask,
        at: u32,
        known: Interval,
        commit_from: i32,
        refutation: Option<u32>,
    ) {
        let commit_from = clamp16(commit_from).max(0);
        let refutation = refutation.map_or(0, |c| c as u8 + 1);
        // The entry as it is stored when (F, V, p) is new or replaces another.
        let fresh = [
            free,
            visited,
            pack(
                at,
                refutation,
                clamp16(known.lo),
                clamp16(known.hi),
                commit_from,
            ),
        ];
        let (shard, home) = self.home(free, visited, at);
        let mut slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        let n = self.slots_per_shard;
        let mut victim = home;
        let mut victim_width = i32::MIN;
        for probe in 0..PROBES {
            let i = (home + probe) % n;
            let s = &mut slots[i];
            if slot_at(s) == 0 {
                *s = fresh;
                return;
            }
            if s[0] == free && s[1] == visited && slot_at(s) == at + 1 {
                let lo = slot_lo(s).max(clamp16(known.lo));
                let hi = slot_hi(s).min(clamp16(known.hi));
                let c = slot_commit_from(s).max(commit_from);
                let r = if refutation != 0 {
                    refutation
                } else {
                    slot_refutation(s)
                };
                s[2] = pack(at, r, lo, hi, c);
                return;
            }
            let width = i32::from(slot_hi(s)) - i32::from(slot_lo(s));
            if width > victim_width {
                victim_width = width;
                victim = i;
            }
        }
        slots[victim] = fresh;
    }
}

/// What the [`OptCache`] knows about OPT of a polygon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptKnown {
    /// OPT exactly.
    Exact(u32),
    /// A proven lower bound (the exact value was not needed yet).
    AtLeast(u32),
}

const EXACT_FLAG: u64 = 1 << 32;

/// A bounded shared cache of OPT (or a proven lower bound on it) by polygon.
pub struct OptCache {
    shards: Vec<Mutex<Vec<[u64; 2]>>>,
    slots_per_shard: usize,
}

impl OptCache {
    /// A cache using about `bytes` bytes.
    pub fn with_bytes(bytes: usize) -> OptCache {
        let total = (bytes / 16).max(PROBES * 64).next_power_of_two() / 2;
        let slots_per_shard = (total >> 6).max(PROBES);
        OptCache {
            shards: (0..64)
                .map(|_| Mutex::new(vec![[0u64; 2]; slots_per_shard]))
                .collect(),
            slots_per_shard,
        }
    }

    fn home(&self, p: Mask) -> (usize, usize) {
        let h = p.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let h = h ^ (h >> 31);
        (
            (h & 63) as usize,
            ((h >> 6) as usize) % self.slots_per_shard,
        )
    }

    /// What is known about OPT of `p` (which is never 0: it holds the start).
    pub fn get(&self, p: Mask) -> Option<OptKnown> {
        let (shard, home) = self.home(p);
        let slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        (0..PROBES)
            .map(|probe| slots[(home + probe) % self.slots_per_shard])
            .take_while(|s| s[0] != 0)
            .find(|s| s[0] == p)
            .map(|s| {
                if s[1] & EXACT_FLAG != 0 {
                    OptKnown::Exact(s[1] as u32)
                } else {
                    OptKnown::AtLeast(s[1] as u32)
                }
            })
    }

    /// Stores what is known about OPT of `p` (replacing the home slot when the window is
    /// full). An exact value is never replaced by a bound.
    pub fn put(&self, p: Mask, known: OptKnown) {
        let (shard, home) = self.home(p);
        let mut slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        let n = self.slots_per_shard;
        let at = (0..PROBES)
            .map(|probe| (home + probe) % n)
            .find(|&i| slots[i][0] == 0 || slots[i][0] == p)
            .unwrap_or(home);
        if slots[at][0] == p && slots[at][1] & EXACT_FLAG != 0 {
            return;
        }
        slots[at] = [
            p,
            match known {
                OptKnown::Exact(v) => u64::from(v) | EXACT_FLAG,
                OptKnown::AtLeast(v) => u64::from(v),
            },
        ];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_narrow_and_survive_a_full_table() {
        let m = Memo::with_bytes(1);
        assert_eq!(m.get(3, 1, 0), UNKNOWN_ENTRY);
        m.narrow(
            3,
            1,
            0,
            Interval {
                lo: 4,
                hi: i32::MAX,
            },
        );
        m.narrow(
            3,
            1,
            0,
            Interval {
                lo: i32::MIN,
                hi: 9,
            },
        );
        assert_eq!(m.get(3, 1, 0).need, Interval { lo: 4, hi: 9 });
        assert_eq!(m.get(3, 1, 0).commit_from, 0);
        // The commit bound only rises, and survives later narrowing.
        m.learn(3, 1, 0, UNKNOWN, 7, Some(2));
        m.learn(3, 1, 0, UNKNOWN, 5, None);
        m.narrow(3, 1, 0, Interval { lo: 5, hi: 8 });
        assert_eq!(
            m.get(3, 1, 0),
            Entry {
                need: Interval { lo: 5, hi: 8 },
                commit_from: 7,
                refutation: Some(2),
            }
        );
        m.learn(3, 1, 0, UNKNOWN, i32::MAX, Some(63));
        assert_eq!(m.get(3, 1, 0).refutation, Some(63));
        assert_eq!(m.get(3, 1, 0).commit_from, i32::MAX);
        // Far more keys than slots: every answer is either unknown or what was stored.
        for k in 1..100_000u64 {
            m.narrow(k, k, 1, Interval { lo: 1, hi: 2 });
        }
        for k in 1..100_000u64 {
            let got = m.get(k, k, 1).need;
            assert!(got == UNKNOWN || got == Interval { lo: 1, hi: 2 });
        }
        let c = OptCache::with_bytes(1);
        c.put(0b111, OptKnown::AtLeast(2));
        assert_eq!(c.get(0b111), Some(OptKnown::AtLeast(2)));
        c.put(0b111, OptKnown::Exact(4));
        c.put(0b111, OptKnown::AtLeast(2));
        assert_eq!(c.get(0b111), Some(OptKnown::Exact(4)));
        assert_eq!(c.get(0b101), None);
    }
}
