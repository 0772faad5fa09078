"""What an SDRE block does when a frozen-state solve cannot be trusted.

A solve *fails* when the model cannot be evaluated at the state (a drive
singularity, an assembly failure, an SDC outside its domain, a non-finite
``A(x)``), when a weight callable returns an invalid weight, when the
Riccati equation has no verified stabilizing solution, when a pointwise
check fails, or when the control it produces is not finite.  The policy
decides, and the block logs the decision in the ``action`` column:

``'raise'``
    raise the error (``action='raised'``);
``'hold'``
    keep using the last good frozen law (``'held'``);
``'warn'``
    issue a :class:`RuntimeWarning` and use the new, failed solution if
    there is one, else the last good law (``'warned'`` / ``'held'``).

With no good law to fall back on, every policy raises.
"""

from .exceptions import SDREArgumentError

__all__ = ["POLICIES", "FailurePolicy"]

POLICIES = ("raise", "hold", "warn")


class FailurePolicy:
    """The ``on_failure`` policy of an SDRE block.

    Examples
    --------
    >>> from sdrectl.policy import FailurePolicy
    >>> p = FailurePolicy('hold')
    >>> p.action(candidate=True, last_good=True), p.action(False, False)
    ('held', 'raised')
    >>> FailurePolicy('warn').action(candidate=True, last_good=False)
    'warned'
    """

    def __init__(self, on_failure: str) -> None:
        if on_failure not in POLICIES:
            raise SDREArgumentError(
                f"on_failure must be one of {POLICIES}; received "
                f"{on_failure!r}")
        self.name = on_failure

    @property
    def warns(self) -> bool:
        """Whether a failure also issues a RuntimeWarning."""
        return self.name == "warn"

    def action(self, candidate: bool, last_good: bool) -> str:
        """``'raised'``, ``'held'`` or ``'warned'`` for one failure.

        Parameters
        ----------
        candidate : bool
            A new (failed) solution exists that could be used.
        last_good : bool
            A last good law exists to fall back on.
        """
        if self.name == "raise" or not (candidate or last_good):
            return "raised"
        if last_good and (self.name == "hold" or not candidate):
            return "held"
        return "warned"

    def __repr__(self) -> str:
        return f"FailurePolicy({self.name!r})"
