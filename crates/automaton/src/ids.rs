//! Typed indices: DFA states and alphabet letters, `u32` inside.

macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
        pub struct $name(pub u32);

        impl $name {
            /// The id with index `i`.
            ///
            /// # Panics
            /// If `i` does not fit in a `u32`.
            #[inline]
            pub fn new(i: usize) -> Self {
                Self(u32::try_from(i).expect(concat!(stringify!($name), " overflows u32")))
            }

            /// The index as a `usize`, for indexing slices.
            #[inline]
            pub const fn as_usize(self) -> usize {
                self.0 as usize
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
    /// A state of a [`Dfa`](crate::Dfa): a row of its transition table. The initial state is always `DfaState(0)`.
    DfaState
);
typed_id!(
    /// A letter: an index into the alphabet the [`Dfa`](crate::Dfa) was built over, so `Letter(i)` reads the
    /// byte `alphabet[i]`. Letters whose bytes are equal behave the same.
    Letter
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_display_and_index() {
        assert_eq!(format!("{:?}", DfaState(3)), "DfaState(3)");
        assert_eq!(format!("{:?}", Letter::new(2)), "Letter(2)");
        assert_eq!(DfaState(7).to_string(), "7");
        assert_eq!(Letter(5).as_usize(), 5);
        assert_eq!(usize::from(DfaState(9)), 9);
    }
}
