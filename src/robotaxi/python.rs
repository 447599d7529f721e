//! What the authors' Python process did with its randomness, emulated so that their study
//! run can be replayed draw for draw: CPython's `random` module (MT19937) and the
//! iteration order of a CPython 3.6 set of cells, which decided where objects spawned.

use std::sync::{Arc, Mutex, PoisonError};

use rand_mt::Mt;

use super::field::Point;

/// CPython's `random.Random`: MT19937 with Python's seeding and derived draws.
#[derive(Debug, Clone)]
pub struct PyRandom {
    twister: Mt,
}

impl PyRandom {
    /// `random.Random(seed)` for a non-negative integer seed.
    pub fn new(seed: u64) -> Self {
        Self { twister: Mt::new_with_key(seed_key(seed)) }
    }

    /// `random.seed(seed)`.
    pub fn seed(&mut self, seed: u64) {
        self.twister.reseed_with_key(seed_key(seed));
    }

    /// `random.getrandbits(bits)` for 1 to 32 bits.
    pub fn getrandbits(&mut self, bits: u32) -> u32 {
        self.twister.next_u32() >> (32 - bits.clamp(1, 32))
    }

    /// `random.random()`: a 53-bit double from two outputs.
    pub fn random(&mut self) -> f64 {
        let high = f64::from(self.twister.next_u32() >> 5);
        let low = f64::from(self.twister.next_u32() >> 6);
        (high * 67_108_864.0 + low) / 9_007_199_254_740_992.0
    }

    /// `random._randbelow(n)`: rejection sampling on `getrandbits(n.bit_length())`.
    pub fn below(&mut self, n: u32) -> u32 {
        if n == 0 {
            return 0;
        }
        let bits = u32::BITS - n.leading_zeros();
        loop {
            let candidate = self.getrandbits(bits);
            if candidate < n {
                return candidate;
            }
        }
    }

    /// `random.randint(low, high)`, both ends included.
    pub fn randint(&mut self, low: u32, high: u32) -> u32 {
        low + self.below(high.saturating_sub(low) + 1)
    }
}

/// CPython turns an integer seed into 32-bit words, least significant first.
fn seed_key(seed: u64) -> Vec<u32> {
    let (low, high) = (seed as u32, (seed >> 32) as u32);
    if high == 0 { vec![low] } else { vec![low, high] }
}

/// One [`PyRandom`] stream shared by the environment and the agent, as the authors'
/// process had one global `random`.
#[derive(Debug, Clone)]
pub struct SharedPyRandom(Arc<Mutex<PyRandom>>);

impl SharedPyRandom {
    pub fn new(random: PyRandom) -> Self {
        Self(Arc::new(Mutex::new(random)))
    }

    /// Runs `draw` on the stream.
    pub fn with<T>(&self, draw: impl FnOnce(&mut PyRandom) -> T) -> T {
        draw(&mut self.0.lock().unwrap_or_else(PoisonError::into_inner))
    }
}

/// CPython 3.6's hash of the tuple `(x, y)` of small non-negative ints (an int hashes
/// to itself).
fn tuple_hash(point: Point) -> u64 {
    let mut acc: u64 = 0x0034_5678;
    let mut mult: u64 = 1_000_003;
    let items = [point.x, point.y];
    for (i, value) in items.iter().enumerate() {
        let remaining = (items.len() - 1 - i) as u64;
        acc = (acc ^ i64::from(*value) as u64).wrapping_mul(mult);
        mult = mult.wrapping_add(82_520 + remaining + remaining);
    }
    acc = acc.wrapping_add(97_531);
    if acc == u64::MAX { u64::MAX - 1 } else { acc }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Unused,
    /// A removed entry: probing continues past it.
    Dummy,
    Active(Point, u64),
}

/// A set of cells iterating in the order a CPython 3.6 `set` would: open addressing
/// (`Objects/setobject.c`: 9 linear probes, then perturbed jumps; grow to 4x the entries
/// once two thirds are filled; removed entries leave dummies), so the order depends on
/// the whole history of inserts and removals.
#[derive(Debug, Clone)]
pub struct CellSet {
    slots: Vec<Slot>,
    filled: usize,
    used: usize,
}

const LINEAR_PROBES: usize = 9;
const PERTURB_SHIFT: u32 = 5;
const MIN_SIZE: usize = 8;

/// The slots CPython visits for `hash` in a table of `mask + 1` slots.
fn probe(hash: u64, mask: usize) -> impl Iterator<Item = usize> {
    let mut perturb = hash;
    let mut base = (hash as usize) & mask;
    let mut offset = 0;
    std::iter::from_fn(move || {
        let linear = base + LINEAR_PROBES <= mask;
        if offset > 0 && (!linear || offset > LINEAR_PROBES) {
            perturb >>= PERTURB_SHIFT;
            base = (base.wrapping_mul(5).wrapping_add(1).wrapping_add(perturb as usize)) & mask;
            offset = 0;
        }
        let slot = base + offset;
        offset += 1;
        Some(slot)
    })
}

impl CellSet {
    /// The set built by adding `cells` in order.
    pub fn new(cells: impl IntoIterator<Item = Point>) -> Self {
        let mut set = Self { slots: vec![Slot::Unused; MIN_SIZE], filled: 0, used: 0 };
        for cell in cells {
            set.insert(cell);
        }
        set
    }

    fn mask(&self) -> usize {
        self.slots.len() - 1
    }

    pub fn len(&self) -> usize {
        self.used
    }

    pub fn is_empty(&self) -> bool {
        self.used == 0
    }

    /// The cells in iteration order (`list(the_set)`).
    pub fn iter(&self) -> impl Iterator<Item = Point> + '_ {
        self.slots.iter().filter_map(|slot| match slot {
            Slot::Active(point, _) => Some(*point),
            _ => None,
        })
    }

    pub fn insert(&mut self, cell: Point) {
        let hash = tuple_hash(cell);
        let mut free = None;
        for index in probe(hash, self.mask()) {
            match self.slots[index] {
                Slot::Unused => {
                    if let Some(free) = free {
                        self.slots[free] = Slot::Active(cell, hash);
                        self.used += 1;
                        return;
                    }
                    self.slots[index] = Slot::Active(cell, hash);
                    self.filled += 1;
                    self.used += 1;
                    if self.filled * 3 >= self.mask() * 2 {
                        self.resize(self.used * 4);
                    }
                    return;
                }
                Slot::Dummy => {
                    free.get_or_insert(index);
                }
                Slot::Active(point, _) if point == cell => return,
                Slot::Active(..) => {}
            }
        }
    }

    /// Removes `cell` if present (`set.discard`).
    pub fn remove(&mut self, cell: Point) {
        let hash = tuple_hash(cell);
        for index in probe(hash, self.mask()) {
            match self.slots[index] {
                Slot::Unused => return,
                Slot::Active(point, _) if point == cell => {
                    self.slots[index] = Slot::Dummy;
                    self.used -= 1;
                    return;
                }
                _ => {}
            }
        }
    }

    fn resize(&mut self, least: usize) {
        let mut size = MIN_SIZE;
        while size <= least {
            size <<= 1;
        }
        let old = std::mem::replace(&mut self.slots, vec![Slot::Unused; size]);
        let mask = self.mask();
        self.used = 0;
        for slot in old {
            if let Slot::Active(_, hash) = slot {
                if let Some(index) = probe(hash, mask).find(|&i| self.slots[i] == Slot::Unused) {
                    self.slots[index] = slot;
                    self.used += 1;
                }
            }
        }
        self.filled = self.used;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Expected values from CPython itself (3.11; `random` is unchanged since 3.2):
    // python3 -c "import random; r = random.Random(158462555);
    //   print([r.getrandbits(32) for _ in range(4)]); print(repr(r.random()), repr(r.random()));
    //   print([r.randint(12345, 99999) for _ in range(3)]);
    //   print([r.randint(0, 2) for _ in range(10)]); print([r.choice(range(35)) for _ in range(10)]);
    //   r.seed(2**40 + 7); print([r.getrandbits(32) for _ in range(2)])"
    #[test]
    fn draws_as_cpython_does() {
        let mut random = PyRandom::new(158_462_555);
        let words: Vec<u32> = (0..4).map(|_| random.getrandbits(32)).collect();
        assert_eq!(words, [325_124_886, 1_333_546_467, 2_932_715_054, 3_381_175_019]);
        assert!((random.random() - 0.395_184_495_513_454_47).abs() < 1e-17);
        assert!((random.random() - 0.657_302_914_767_453).abs() < 1e-17);
        let seeds: Vec<u32> = (0..3).map(|_| random.randint(12_345, 99_999)).collect();
        assert_eq!(seeds, [57_789, 13_233, 84_183]);
        let policies: Vec<u32> = (0..10).map(|_| random.randint(0, 2)).collect();
        assert_eq!(policies, [2, 0, 1, 1, 1, 1, 0, 2, 2, 1]);
        let choices: Vec<u32> = (0..10).map(|_| random.below(35)).collect();
        assert_eq!(choices, [33, 13, 16, 3, 13, 13, 12, 16, 34, 20]);
        random.seed((1 << 40) + 7);
        assert_eq!(
            [random.getrandbits(32), random.getrandbits(32)],
            [2_635_837_658, 3_209_733_218]
        );
    }

    // The order a CPython 3.6 set gives, from the authors' Py36Set (checked there against
    // CPython 3.6.15): in the reference study_agent.py's namespace,
    //   s = Py36Set(Point(x, y) for y in range(8) for x in range(8)
    //               if 1 <= x <= 6 and 1 <= y <= 6 and (x, y) != (4, 3))
    //   s.remove(Point(4, 4)); s.remove(Point(1, 1)); s.add(Point(4, 4)); print(list(s))
    #[test]
    fn iterates_as_a_cpython_36_set() {
        let start = Point::new(4, 3);
        let mut set = CellSet::new(Point::interior().filter(|&p| p != start));
        set.remove(Point::new(4, 4));
        set.remove(Point::new(1, 1));
        set.insert(Point::new(4, 4));
        let expected = [
            (1, 3),
            (6, 6),
            (5, 6),
            (2, 1),
            (6, 2),
            (1, 6),
            (5, 1),
            (2, 5),
            (1, 2),
            (3, 3),
            (5, 5),
            (4, 4),
            (6, 3),
            (1, 5),
            (3, 6),
            (2, 2),
            (3, 4),
            (4, 1),
            (6, 4),
            (3, 2),
            (5, 4),
            (2, 6),
            (4, 5),
            (1, 4),
            (2, 3),
            (4, 2),
            (6, 5),
            (5, 3),
            (3, 5),
            (4, 6),
            (6, 1),
            (3, 1),
            (5, 2),
            (2, 4),
        ]
        .map(|(x, y)| Point::new(x, y));
        assert_eq!(set.iter().collect::<Vec<_>>(), expected);
        assert_eq!(set.len(), 34);
        assert_eq!(tuple_hash(Point::new(3, 5)), 3_713_083_796_996_318_431);
    }

    #[test]
    fn removing_what_is_absent_changes_nothing() {
        let mut set = CellSet::new([Point::new(1, 1), Point::new(2, 2)]);
        set.remove(Point::new(3, 3));
        set.insert(Point::new(1, 1));
        assert_eq!(set.len(), 2);
    }
}
