//! Exact policy evaluation (sparse LU) and seeded parallel Monte Carlo simulation
