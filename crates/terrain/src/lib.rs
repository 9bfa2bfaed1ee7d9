//! World builder: ESRI ASCII elevation grids to risk-aware grid LCMDPs, and figures
