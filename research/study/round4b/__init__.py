"""Round 4b analysis: nudges repeated before the previous one could be seen landed."""
