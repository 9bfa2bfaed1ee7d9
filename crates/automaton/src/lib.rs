//! Task specifications (regular expressions, formal languages) to complete minimal DFAs
