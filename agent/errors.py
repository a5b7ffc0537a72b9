"""The agent's error tree."""

from __future__ import annotations


class AgentError(Exception):
    """Base of every error the agent package raises."""


class SpecError(AgentError, ValueError):
    """A bad element, objective, scenario space, training spec or hyperparameter file.

    The message names the field, the bad value and what is valid.
    """


class RunError(AgentError):
    """A run folder that is missing or incomplete; the message names the missing file."""
