//! Storm's explicit DRN format (placeholder, being written).
