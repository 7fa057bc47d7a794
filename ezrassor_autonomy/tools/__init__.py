"""Developer tools (fault injection for the reliability suite)."""
