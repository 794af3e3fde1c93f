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

#[derive(Clone, Copy, Default)]
struct Slot {
    free: Mask,
    visited: Mask,
    // Position + 1; 0 marks an empty slot.
    at: u8,
    lo: i16,
    hi: i16,
}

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
                .map(|_| Mutex::new(vec![Slot::default(); slots_per_shard]))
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
    pub fn get(&self, free: Mask, visited: Mask, at: u32) -> Interval {
        let (shard, home) = self.home(free, visited, at);
        let slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        for probe in 0..PROBES {
            let s = &slots[(home + probe) % self.slots_per_shard];
            if s.at == 0 {
                break;
            }
            if s.free == free && s.visited == visited && u32::from(s.at) == at + 1 {
                return Interval {
                    lo: widen(s.lo),
                    hi: widen(s.hi),
                };
            }
        }
        UNKNOWN
    }

    /// Narrows what is known about (F, V, p) to its intersection with `known`.
    pub fn narrow(&self, free: Mask, visited: Mask, at: u32, known: Interval) {
        let (shard, home) = self.home(free, visited, at);
        let mut slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        let n = self.slots_per_shard;
        let mut victim = home;
        let mut victim_width = i32::MIN;
        for probe in 0..PROBES {
            let i = (home + probe) % n;
            let s = &mut slots[i];
            if s.at == 0 {
                *s = Slot {
                    free,
                    visited,
                    at: (at + 1) as u8,
                    lo: clamp16(known.lo),
                    hi: clamp16(known.hi),
                };
                return;
            }
            if s.free == free && s.visited == visited && u32::from(s.at) == at + 1 {
                s.lo = s.lo.max(clamp16(known.lo));
                s.hi = s.hi.min(clamp16(known.hi));
                return;
            }
            let width = i32::from(s.hi) - i32::from(s.lo);
            if width > victim_width {
                victim_width = width;
                victim = i;
            }
        }
        slots[victim] = Slot {
            free,
            visited,
            at: (at + 1) as u8,
            lo: clamp16(known.lo),
            hi: clamp16(known.hi),
        };
    }
}

/// A bounded shared cache of OPT by polygon.
pub struct OptCache {
    shards: Vec<Mutex<Vec<(Mask, u8)>>>,
    slots_per_shard: usize,
}

impl OptCache {
    /// A cache using about `bytes` bytes.
    pub fn with_bytes(bytes: usize) -> OptCache {
        let total = (bytes / 16).max(PROBES * 64).next_power_of_two() / 2;
        let slots_per_shard = (total >> 6).max(PROBES);
        OptCache {
            shards: (0..64)
                .map(|_| Mutex::new(vec![(0, 0); slots_per_shard]))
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

    /// The cached OPT of `p` (which is never 0: it holds the start).
    pub fn get(&self, p: Mask) -> Option<u32> {
        let (shard, home) = self.home(p);
        let slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        (0..PROBES)
            .map(|probe| slots[(home + probe) % self.slots_per_shard])
            .take_while(|s| s.0 != 0)
            .find(|s| s.0 == p)
            .map(|s| u32::from(s.1))
    }

    /// Stores OPT of `p` (replacing the home slot when the window is full).
    pub fn put(&self, p: Mask, opt: u32) {
        let (shard, home) = self.home(p);
        let mut slots = self.shards[shard].lock().unwrap_or_else(|e| e.into_inner());
        let n = self.slots_per_shard;
        let at = (0..PROBES)
            .map(|probe| (home + probe) % n)
            .find(|&i| slots[i].0 == 0 || slots[i].0 == p)
            .unwrap_or(home);
        slots[at] = (p, opt as u8);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_narrow_and_survive_a_full_table() {
        let m = Memo::with_bytes(1);
        assert_eq!(m.get(3, 1, 0), UNKNOWN);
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
        assert_eq!(m.get(3, 1, 0), Interval { lo: 4, hi: 9 });
        // Far more keys than slots: every answer is either unknown or what was stored.
        for k in 1..100_000u64 {
            m.narrow(k, k, 1, Interval { lo: 1, hi: 2 });
        }
        for k in 1..100_000u64 {
            let got = m.get(k, k, 1);
            assert!(got == UNKNOWN || got == Interval { lo: 1, hi: 2 });
        }
        let c = OptCache::with_bytes(1);
        c.put(0b111, 4);
        assert_eq!(c.get(0b111), Some(4));
        assert_eq!(c.get(0b101), None);
    }
}
