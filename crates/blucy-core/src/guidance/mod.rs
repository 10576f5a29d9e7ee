//! guidance (in progress).
