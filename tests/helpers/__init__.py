"""Test helpers shared by the tests and benchmarks (the private sound server, the import graph)."""
