//! Typed indices. Every id is a `u32` inside: products reach millions of states, and half the width of a
//! `usize` halves the memory of every index array.

macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
        pub struct $name(u32);

        impl $name {
            /// The id with index `i`.
            ///
            /// # Panics
            /// If `i` does not fit in a `u32` (models are limited to 2^32 - 1 items of each kind).
            #[inline]
            #[track_caller]
            pub fn new(i: usize) -> Self {
                Self(u32::try_from(i).expect(concat!(stringify!($name), " overflows u32")))
            }

            /// The id with index `i`, or `None` if `i` does not fit in a `u32`.
            #[inline]
            pub fn try_new(i: usize) -> Option<Self> {
                u32::try_from(i).ok().map(Self)
            }

            /// The id with index `i` (for constants and `u32` index arrays).
            #[inline]
            pub const fn from_u32(i: u32) -> Self {
                Self(i)
            }

            /// The index as a `usize`, for indexing slices.
            #[inline]
            pub const fn as_usize(self) -> usize {
                self.0 as usize
            }

            /// The index as a `u32`, as stored in index arrays.
            #[inline]
            pub const fn as_u32(self) -> u32 {
                self.0
            }
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}({})", stringify!($name), self.0)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}", self.0)
            }
        }

        impl From<$name> for usize {
            #[inline]
            fn from(id: $name) -> usize {
                id.as_usize()
            }
        }
    };
}

typed_id!(
    /// A state of a model (row group of the transition matrix, and column index of its successors).
    StateId
);
typed_id!(
    /// A choice: one (state, action) pair, i.e. one row of the transition matrix.
    ChoiceId
);
typed_id!(
    /// A named cost (one column of the cost matrix).
    CostId
);
typed_id!(
    /// An action name, interned: the `up` of every state shares one id.
    ActionId
);
typed_id!(
    /// An atomic proposition (a label name such as `A`, `goal` or `init`).
    PropId
);
typed_id!(
    /// A symbol of the label alphabet: one distinct *set* of propositions that some state carries.
    SymbolId
);
