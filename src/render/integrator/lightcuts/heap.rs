//! A cut's max-heap of entries ordered by key (largest bound first; ties by the smaller id,
//! so refinement order is deterministic). The heap itself holds only (key, id, slot); the
//! entries stay in slots beside it. A sift then moves 16 bytes instead of a whole entry:
//! mdlc's cuts hold 10^4 to 10^5 pairs, and popping whole entries (72 bytes) was 11% of a
//! tableau-paper render.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// What the heap orders: an entry's key and id, and where the entry is.
#[derive(Clone, Copy, Debug)]
struct Ranked<Id> {
    key: f32,
    id: Id,
    slot: u32,
}

impl<Id: Ord> PartialEq for Ranked<Id> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl<Id: Ord> Eq for Ranked<Id> {}
impl<Id: Ord> PartialOrd for Ranked<Id> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<Id: Ord> Ord for Ranked<Id> {
    fn cmp(&self, o: &Self) -> Ordering {
        self.key.total_cmp(&o.key).then(o.id.cmp(&self.id))
    }
}

/// An entry the heap can order: its key and its id (unique among the entries at once).
pub(crate) trait Keyed {
    type Id: Ord + Copy;
    fn key(&self) -> f32;
    fn id(&self) -> Self::Id;
}

pub(crate) struct CutHeap<E: Keyed> {
    order: BinaryHeap<Ranked<E::Id>>,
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
        self.order.push(Ranked { key: e.key(), id: e.id(), slot });
    }

    /// The largest key.
    pub fn peek_key(&self) -> Option<f32> {
        self.order.peek().map(|r| r.key)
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
