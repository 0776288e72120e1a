"""Round 4 analyses: smoothing against threshold, where voice-alone time goes."""
