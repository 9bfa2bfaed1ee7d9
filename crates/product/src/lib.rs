//! Products of a labeled CMDP with DFAs, full and reachable-only, built in parallel
