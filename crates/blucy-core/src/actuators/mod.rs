//! actuators (in progress).
