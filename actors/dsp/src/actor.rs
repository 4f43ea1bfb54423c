//! actor placeholder
