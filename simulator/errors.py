"""The simulator's error tree."""

from __future__ import annotations


class SimulationError(Exception):
    """Base of every error the simulator raises."""


class ScenarioError(SimulationError, ValueError):
    """An unknown scenario or a parameter outside its range; the message lists what is valid."""


class SetpointError(SimulationError, ValueError):
    """A value an operator may not set: unknown tag, out of range, or wrong controller mode."""


class IntegrationError(SimulationError):
    """The integration failed or left the physical domain; the message says when and where."""


class InputError(SimulationError, ValueError):
    """Operator inputs or a time step the plant cannot take: the message names the field."""
