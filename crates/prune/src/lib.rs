//! Exact and paper-style pruning of product models before the occupation-measure LP
