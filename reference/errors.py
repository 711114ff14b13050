"""Typed exceptions of the reference generator, all in one place.

Every message leads with the offending name (scenario file, table, parameter or signal) and says
what was expected.
"""

__all__ = ["ContactError", "DivergenceError", "ReferenceGeneratorError", "ScenarioError",
           "SidecarError"]


class ReferenceGeneratorError(Exception):
    """Base class of every error the reference generator raises on purpose."""


class ScenarioError(ReferenceGeneratorError, ValueError):
    """A scenario (TOML file or dict) is malformed or names something unknown.

    Also raised for design errors (uncontrollable pair, Q not PSD, ...) since they come from
    scenario parameters.
    """


class ContactError(ReferenceGeneratorError, RuntimeError):
    """A reference trajectory reaches the magnet face y <= y_min.

    Contact is not modelled by the reference generator: a scenario that reaches it needs a
    different reference (or different parameters).
    """


class DivergenceError(ReferenceGeneratorError, RuntimeError):
    """A reference trajectory became non-finite or the integrator failed."""


class SidecarError(ReferenceGeneratorError, ValueError):
    """A ``<scenario>_ref.opt`` sidecar that does not parse, lacks a key or has a wrong value."""
