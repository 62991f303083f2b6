"""Random states and limit-handling problems of the specs (tests and benchmarks)."""
