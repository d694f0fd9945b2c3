//! A cut's max-heap of entries ordered by key (largest bound first; ties by the smaller id,
//! so refinement order is deterministic). The heap itself holds only (key, id, slot); the
//! entries stay in slots beside it. A sift then moves 16 bytes instead of a whole entry:
//! mdlc's cuts hold 10^4 to 10^5 pairs, and popping whole entries (72 bytes) was 11% of a
//! tableau-paper render.

use std::collections::BinaryHeap;

/// What the heap orders: an entry's key and id as two integers whose order is the entries'
/// (key by `f32::total_cmp`, larger first; then id, smaller first), and where the entry is.
/// Integer compares replace a float total order and a tuple compare at every sift step (the
/// same order, so the same pops and the same bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Ranked {
    /// The key's order bits, then the complement of the id's first part.
    high: u64,
    /// The complement of the id's second part.
    low: u32,
    slot: u32,
}

/// `f32::total_cmp`'s step: the bits below the sign flipped where the sign is set (its own
/// inverse), so that the bits compare as an `i32` in the floats' total order.
fn flip_negatives(b: i32) -> i32 {
    b ^ (((b >> 31) as u32) >> 1) as i32
}

/// `f32::total_cmp`'s order as an unsigned integer.
fn order_bits(key: f32) -> u32 {
    (flip_negatives(key.to_bits() as i32) as u32) ^ 0x8000_0000
}

fn key_of_order(o: u32) -> f32 {
    f32::from_bits(flip_negatives((o ^ 0x8000_0000) as i32) as u32)
}

/// An id of a heap entry as one or two integers, ordered as the id is.
pub(crate) trait HeapId: Ord + Copy {
    fn parts(self) -> (u32, u32);
}

impl HeapId for u32 {
    fn parts(self) -> (u32, u32) {
        (self, 0)
    }
}

impl HeapId for (u32, u32) {
    fn parts(self) -> (u32, u32) {
        self
    }
}

impl Ranked {
    fn new(key: f32, id: impl HeapId, slot: u32) -> Ranked {
        let (a, b) = id.parts();
        // Ordered with the slot last: ids are unique among the entries, so it never decides.
        Ranked { high: (order_bits(key) as u64) << 32 | (!a) as u64, low: !b, slot }
    }

    fn key(&self) -> f32 {
        key_of_order((self.high >> 32) as u32)
    }
}

/// An entry the heap can order: its key and its id (unique among the entries at once).
pub(crate) trait Keyed {
    type Id: HeapId;
    fn key(&self) -> f32;
    fn id(&self) -> Self::Id;
}

pub(crate) struct CutHeap<E: Keyed> {
    order: BinaryHeap<Ranked>,
    entries: Vec<E>,
    /// Slots whose entry was popped, to be filled again.
    free: Vec<u32>,
}

impl<E: Keyed + Copy> CutHeap<E> {
    pub fn with_capacity(n: usize) -> Self {
        CutHeap { order: BinaryHeap::with_capacity(n), entries: Vec::with_capacity(n), free: Vec::new() }
    }

    pub fn push(&mut self, e: E) {
        let slot = match self.free.pop() {
            Some(s) => {
                self.entries[s as usize] = e;
                s
            }
            None => {
                self.entries.push(e);
                (self.entries.len() - 1) as u32
            }
        };
        self.order.push(Ranked::new(e.key(), e.id(), slot));
    }

    /// The largest key.
    pub fn peek_key(&self) -> Option<f32> {
        self.order.peek().map(|r| r.key())
    }

    pub fn pop(&mut self) -> Option<E> {
        let r = self.order.pop()?;
        self.free.push(r.slot);
        Some(self.entries[r.slot as usize])
    }

    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// The entries held, in the heap's own order (the same order for the same pushes and
    /// pops, so sums over it repeat bit for bit).
    pub fn iter(&self) -> impl Iterator<Item = &E> {
        self.order.iter().map(|r| &self.entries[r.slot as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    struct E(f32, u32);
    impl Keyed for E {
        type Id = u32;
        fn key(&self) -> f32 {
            self.0
        }
        fn id(&self) -> u32 {
            self.1
        }
    }

    /// The integer order is the float total order then the id's, over keys of every kind
    /// (signed zeros, subnormals, infinities, NaNs of both signs) and ids of two parts.
    #[test]
    fn the_rank_orders_as_the_key_then_the_id() {
        let keys = [f32::NEG_INFINITY, -3.5, -1e-40, -0.0, 0.0, 1e-40, 1e-30, 1.0, 1.0000001, 3e38, f32::INFINITY, f32::NAN, -f32::NAN, f32::from_bits(0x7fc0_0001)];
        let ids = [(0u32, 0u32), (0, 1), (1, 0), (7, u32::MAX), (u32::MAX, 0), (u32::MAX, u32::MAX)];
        for &k in &keys {
            assert_eq!(key_of_order(order_bits(k)).to_bits(), k.to_bits(), "{k} round trip");
            for &k2 in &keys {
                for &i in &ids {
                    for &i2 in &ids {
                        let want = k.total_cmp(&k2).then(i2.cmp(&i));
                        let got = Ranked::new(k, i, 3).cmp(&Ranked::new(k2, i2, 3));
                        assert_eq!(got, want, "({k}, {i:?}) against ({k2}, {i2:?})");
                    }
                }
            }
        }
    }

    #[test]
    fn pops_by_largest_key_then_smallest_id_and_reuses_slots() {
        let mut h = CutHeap::with_capacity(4);
        for e in [E(1.0, 5), E(3.0, 2), E(3.0, 1), E(f32::INFINITY, 9), E(0.5, 0)] {
            h.push(e);
        }
        assert_eq!(h.peek_key(), Some(f32::INFINITY));
        assert_eq!(h.pop(), Some(E(f32::INFINITY, 9)));
        h.push(E(2.0, 7));
        assert_eq!(h.entries.len(), 5, "the popped slot is filled again");
        let order: Vec<E> = std::iter::from_fn(|| h.pop()).collect();
        assert_eq!(order, [E(3.0, 1), E(3.0, 2), E(2.0, 7), E(1.0, 5), E(0.5, 0)]);
        assert_eq!(h.len(), 0);
    }
}
