"""Decoder studies: the evaluation runs behind docs/evaluation.md, the development protocols and
the tables made from their results (all written to docs/results/)."""
