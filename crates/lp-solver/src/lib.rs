//! The occupation-measure linear program of a constrained MDP, solved with clarabel
