//! Typed `u32` indices, the bottom of the workspace (no dependencies).
//!
//! [`typed_id!`] declares a newtype over `u32` for one kind of item (a state, a choice, a DFA letter ...): ids of
//! different kinds do not mix, and half the width of a `usize` halves the memory of every index array (products
//! reach millions of states). Each id type gets
//! - `new(usize)` (panics past `u32::MAX`), `try_new`, `from_u32`, `as_usize`, `as_u32`, and `range(n)`, the ids
//!   `0..n` as an [`IdRange`];
//! - `Debug` as `StateId(3)`, `Display` as `3`, `From<id> for usize`;
//! - `Index` / `IndexMut` of `[T]` and `Vec<T>` by the id, so `dist[s]` reads an array indexed by states;
//! - the [`Id`] trait, for code generic over id types (such as [`range`]).
//!
//! # Example
//! ```
//! ids::typed_id!(
//!     /// A state of some graph.
//!     StateId
//! );
//!
//! let s = StateId::new(3);
//! assert_eq!(format!("{s:?} {s}"), "StateId(3) 3");
//! assert_eq!((s.as_usize(), s.as_u32(), usize::from(s)), (3, 3, 3));
//! assert_eq!(StateId::try_new(1 << 40), None);
//!
//! // Arrays indexed by states read and write through the id.
//! let mut dist = vec![0u32; 5];
//! for s in StateId::range(5) {
//!     dist[s] = 2 * s.as_u32();
//! }
//! assert_eq!(dist[StateId::new(4)], 8);
//! assert_eq!(dist[1..3], [2, 4]); // plain `usize` indexing is unchanged
//!
//! // Any sub-range, from either end.
//! let r: Vec<StateId> = ids::range(2..5).rev().collect();
//! assert_eq!(r, [StateId::new(4), StateId::new(3), StateId::new(2)]);
//! ```
#![deny(missing_docs)]

use std::fmt;
use std::hash::Hash;
use std::iter::FusedIterator;
use std::marker::PhantomData;
use std::ops::Range;

/// What every id type declared by [`typed_id!`] implements: a `u32` index of one kind of item.
pub trait Id: Copy + Ord + Hash + fmt::Debug {
    /// The id with index `i`.
    fn from_u32(i: u32) -> Self;

    /// The index as a `u32`.
    fn as_u32(self) -> u32;

    /// The id with index `i`.
    ///
    /// # Panics
    /// If `i` does not fit in a `u32`.
    #[inline]
    #[track_caller]
    fn from_usize(i: usize) -> Self {
        Self::from_u32(u32::try_from(i).expect("id overflows u32"))
    }

    /// The index as a `usize`.
    #[inline]
    fn as_usize(self) -> usize {
        self.as_u32() as usize
    }
}

/// The ids `range.start..range.end` in increasing order (empty if `start >= end`), double-ended and of known
/// length.
///
/// # Panics
/// If `range.end` (or `range.start`) does not fit in a `u32`.
///
/// # Example
/// ```
/// ids::typed_id!(
///     /// A choice.
///     ChoiceId
/// );
/// let choices: Vec<ChoiceId> = ids::range(3..5).collect();
/// assert_eq!(choices, [ChoiceId::new(3), ChoiceId::new(4)]);
/// assert_eq!(ids::range::<ChoiceId>(5..3).len(), 0);
/// ```
#[inline]
#[track_caller]
pub fn range<I: Id>(range: Range<usize>) -> IdRange<I> {
    let end = u32::try_from(range.end).expect("id range end overflows u32");
    let start = u32::try_from(range.start).expect("id range start overflows u32");
    IdRange { start, end, id: PhantomData }
}

/// An iterator over consecutive ids, from [`range`] or an id type's `range(n)`.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct IdRange<I> {
    start: u32,
    end: u32,
    id: PhantomData<fn() -> I>,
}

impl<I: Id> IdRange<I> {
    /// The indices still to come, as a `usize` range.
    #[inline]
    pub fn indices(&self) -> Range<usize> {
        self.start as usize..(self.end as usize).max(self.start as usize)
    }
}

impl<I: Id> fmt::Debug for IdRange<I> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}..{:?}", I::from_u32(self.start), I::from_u32(self.end))
    }
}

impl<I: Id> Iterator for IdRange<I> {
    type Item = I;

    #[inline]
    fn next(&mut self) -> Option<I> {
        (self.start < self.end).then(|| {
            self.start += 1;
            I::from_u32(self.start - 1)
        })
    }

    #[inline]
    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.end.saturating_sub(self.start) as usize;
        (n, Some(n))
    }

    #[inline]
    fn nth(&mut self, n: usize) -> Option<I> {
        let skip = u32::try_from(n).unwrap_or(u32::MAX).min(self.end.saturating_sub(self.start));
        self.start += skip;
        self.next()
    }
}

impl<I: Id> DoubleEndedIterator for IdRange<I> {
    #[inline]
    fn next_back(&mut self) -> Option<I> {
        (self.start < self.end).then(|| {
            self.end -= 1;
            I::from_u32(self.end)
        })
    }
}

impl<I: Id> ExactSizeIterator for IdRange<I> {}

impl<I: Id> FusedIterator for IdRange<I> {}

/// Declares a typed `u32` index: `typed_id!(/// docs \n Name);` makes `pub struct Name(u32)` with the methods,
/// traits and indexing listed in the [crate docs](crate).
///
/// The indexing impls are `Index<Name> for [T]` and `for Vec<T>` (and `IndexMut`), written in the crate that
/// declares the id, where the orphan rule allows them. Indexing by `usize` is unchanged.
///
/// # Example
/// ```
/// ids::typed_id!(
///     /// A letter of an alphabet.
///     Letter
/// );
/// let mut counts = [0u8; 3];
/// counts[Letter::new(2)] += 1;
/// assert_eq!(counts, [0, 0, 1]);
/// assert_eq!(Letter::range(3).map(usize::from).sum::<usize>(), 3);
/// assert_eq!(format!("{:?}", Letter::range(2)), "Letter(0)..Letter(2)");
/// ```
#[macro_export]
macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
        pub struct $name(u32);

        impl $name {
            /// The id with index `i`.
            ///
            /// # Panics
            /// If `i` does not fit in a `u32` (at most 2^32 - 1 items of each kind).
            #[inline]
            #[track_caller]
            pub fn new(i: usize) -> Self {
                Self(::core::convert::TryFrom::try_from(i).expect(concat!(stringify!($name), " overflows u32")))
            }

            /// The id with index `i`, or `None` if `i` does not fit in a `u32`.
            #[inline]
            pub fn try_new(i: usize) -> ::core::option::Option<Self> {
                <u32 as ::core::convert::TryFrom<usize>>::try_from(i).ok().map(Self)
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

            /// The ids `0..n` in increasing order.
            ///
            /// # Panics
            /// If `n` does not fit in a `u32`.
            #[inline]
            #[track_caller]
            pub fn range(n: usize) -> $crate::IdRange<Self> {
                $crate::range(0..n)
            }
        }

        impl $crate::Id for $name {
            #[inline]
            fn from_u32(i: u32) -> Self {
                Self(i)
            }

            #[inline]
            fn as_u32(self) -> u32 {
                self.0
            }
        }

        impl ::core::fmt::Debug for $name {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                write!(f, "{}({})", stringify!($name), self.0)
            }
        }

        impl ::core::fmt::Display for $name {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                write!(f, "{}", self.0)
            }
        }

        impl ::core::convert::From<$name> for usize {
            #[inline]
            fn from(id: $name) -> usize {
                id.as_usize()
            }
        }

        impl<T> ::core::ops::Index<$name> for [T] {
            type Output = T;
            #[inline]
            fn index(&self, id: $name) -> &T {
                &self[id.as_usize()]
            }
        }

        impl<T> ::core::ops::IndexMut<$name> for [T] {
            #[inline]
            fn index_mut(&mut self, id: $name) -> &mut T {
                &mut self[id.as_usize()]
            }
        }

        impl<T> ::core::ops::Index<$name> for ::std::vec::Vec<T> {
            type Output = T;
            #[inline]
            fn index(&self, id: $name) -> &T {
                &self[id.as_usize()]
            }
        }

        impl<T> ::core::ops::IndexMut<$name> for ::std::vec::Vec<T> {
            #[inline]
            fn index_mut(&mut self, id: $name) -> &mut T {
                &mut self[id.as_usize()]
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    typed_id!(
        /// A test id.
        TestId
    );

    #[test]
    fn range_is_exact_double_ended_and_fused() {
        let mut r = TestId::range(4);
        assert_eq!(r.len(), 4);
        assert_eq!(r.next(), Some(TestId::new(0)));
        assert_eq!(r.next_back(), Some(TestId::new(3)));
        assert_eq!(r.indices(), 1..3);
        assert_eq!(r.len(), 2);
        assert_eq!(r.nth(1), Some(TestId::new(2)));
        assert_eq!((r.next(), r.next_back(), r.len()), (None, None, 0));
        assert_eq!(range::<TestId>(3..3).count(), 0);
        assert_eq!(range::<TestId>(usize::MAX >> 40..(usize::MAX >> 40) + 2).nth(usize::MAX), None);
        assert_eq!(format!("{:?}", range::<TestId>(1..2)), "TestId(1)..TestId(2)");
    }

    #[test]
    fn generic_and_inherent_agree() {
        let i = <TestId as Id>::from_usize(7);
        assert_eq!(i, TestId::new(7));
        assert_eq!(Id::as_usize(i), 7);
        assert_eq!(TestId::try_new(usize::MAX), None);
        assert_eq!(TestId::default(), TestId::from_u32(0));
    }

    #[test]
    #[should_panic(expected = "TestId overflows u32")]
    fn new_panics_past_u32() {
        TestId::new(1 << 33);
    }

    #[test]
    fn indexing_by_id() {
        let mut v = vec![1, 2, 3];
        v[TestId::new(1)] = 5;
        let s: &mut [i32] = &mut v;
        s[TestId::new(2)] += 1;
        assert_eq!(v, [1, 5, 4]);
        // Integer literals still index by `usize`.
        assert_eq!(v[0], 1);
    }
}
