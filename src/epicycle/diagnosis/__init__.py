"""The diagnosis layer: the N f_c crack feature and its curves, parameter sweeps of feature
cases, POD after MIL-HDBK-1823A, detection studies and their statistics, the diagnosis of a
record, and the paper's inversion of a feature curve."""
