//! Three-valued booleans: the result of comparing intervals.

/// The outcome of a comparison on intervals: definitely false, definitely true, or
/// "both are possible" (the interpreter then runs both sides of a branch and merges them).
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tri {
    False = 0,
    True = 1,
    Both = 2,
}

impl Tri {
    /// `True` for `true`, `False` for `false`.
    #[inline]
    pub fn from_bool(b: bool) -> Tri {
        if b { Tri::True } else { Tri::False }
    }

    /// Three-valued conjunction (Kleene): false if either side is surely false.
    #[inline]
    pub fn and(self, other: Tri) -> Tri {
        match (self, other) {
            (Tri::False, _) | (_, Tri::False) => Tri::False,
            (Tri::True, Tri::True) => Tri::True,
            _ => Tri::Both,
        }
    }

    /// Three-valued disjunction (Kleene): true if either side is surely true.
    #[inline]
    pub fn or(self, other: Tri) -> Tri {
        match (self, other) {
            (Tri::True, _) | (_, Tri::True) => Tri::True,
            (Tri::False, Tri::False) => Tri::False,
            _ => Tri::Both,
        }
    }

    /// Negation: `Both` stays `Both`.
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn not(self) -> Tri {
        match self {
            Tri::False => Tri::True,
            Tri::True => Tri::False,
            Tri::Both => Tri::Both,
        }
    }

    /// Set union of the possible outcomes (used when merging two paths).
    #[inline]
    pub fn union(self, other: Tri) -> Tri {
        if self == other { self } else { Tri::Both }
    }

    /// Can the condition be true?
    #[inline]
    pub fn may_be_true(self) -> bool {
        self != Tri::False
    }

    /// Can the condition be false?
    #[inline]
    pub fn may_be_false(self) -> bool {
        self != Tri::True
    }
}
