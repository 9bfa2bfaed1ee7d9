//! Typed indices: DFA states and alphabet letters, `u32` inside (the workspace's one `typed_id!` macro, from
//! the `ids` crate).

ids::typed_id!(
    /// A state of a [`Dfa`](crate::Dfa): a row of its transition table. The initial state is always `DfaState::new(0)`.
    DfaState
);
ids::typed_id!(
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
