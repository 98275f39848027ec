"""Agents: the protocol every agent implements, the registry, and the agents themselves."""
