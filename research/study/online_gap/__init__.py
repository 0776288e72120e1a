"""Why the online accuracy is below the offline one: streamed blocks, the loop's own measure, the
HITL gain from kept episodes (results in docs/results/study/online_gap/)."""
