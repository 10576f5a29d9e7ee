//! Control: the composite-learning NAISMC (eqs 24-34) and the baselines.
