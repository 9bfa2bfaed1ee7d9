//! Typed indices: DFA states and alphabet letters, `u32` inside.

macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
        pub struct $name(u32);

        impl $name {
            /// The id with index `i`.
            ///
            /// # Panics
            /// If `i` does not fit in a `u32`.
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
    /// A state of a [`Dfa`](crate::Dfa): a row of its transition table. The initial state is always `DfaState::new(0)`.
    DfaState
);
typed_id!(
    /// A letter: an index into the alphabet the [`Dfa`](crate::Dfa) was built over, so `Letter::new(i)` reads the
    /// byte `alphabet[i]`. Letters whose bytes are equal behave the same.
    Letter
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_display_and_index() {
        assert_eq!(format!("{:?}", DfaState::new(3)), "DfaState(3)");
        assert_eq!(format!("{:?}", Letter::new(2)), "Letter(2)");
        assert_eq!(DfaState::new(7).to_string(), "7");
        assert_eq!(Letter::new(5).as_usize(), 5);
        assert_eq!(usize::from(DfaState::new(9)), 9);
    }
}
