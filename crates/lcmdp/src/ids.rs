//! Typed indices (the workspace's one `typed_id!` macro, from the `ids` crate). Every id is a `u32` inside:
//! products reach millions of states, and half the width of a `usize` halves the memory of every index array.

ids::typed_id!(
    /// A state of a model (row group of the transition matrix, and column index of its successors).
    StateId
);
ids::typed_id!(
    /// A choice: one (state, action) pair, i.e. one row of the transition matrix.
    ChoiceId
);
ids::typed_id!(
    /// A named cost (one column of the cost matrix).
    CostId
);
ids::typed_id!(
    /// An action name, interned: the `up` of every state shares one id.
    ActionId
);
ids::typed_id!(
    /// An atomic proposition (a label name such as `A`, `goal` or `init`).
    PropId
);
ids::typed_id!(
    /// A symbol of the label alphabet: one distinct *set* of propositions that some state carries.
    SymbolId
);
