"""Online adaptation from HITL corrections (issue 6): offline session, loop sessions, ceiling,
latency (results in docs/results/adaptation/)."""
