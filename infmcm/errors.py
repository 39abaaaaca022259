"""The package's own exceptions.

Every error names the component at fault and says what to do about it. They are raised
where the mistake is made: a :class:`ModelError` while a model is declared, a
:class:`TranscriptionError` while it is turned into a Pyomo model, a :class:`SolveError`
when IPOPT does not return an acceptable point, a :class:`SetupError` when the toolchain
(PyNumero's ASL library, the external function library, cyipopt) is missing.
"""


class InfmcmError(Exception):
    """Base class of every error raised by infmcm."""


class ModelError(InfmcmError, ValueError):
    """A model component was declared with invalid data or used where it cannot be."""


class TranscriptionError(InfmcmError):
    """A valid model could not be transcribed with the requested options."""


class SolveError(InfmcmError):
    """IPOPT did not converge; the message carries IPOPT's own status."""

    def __init__(self, message, status=None, results=None):
        super().__init__(message)
        self.status = status
        self.results = results


class SetupError(InfmcmError, RuntimeError):
    """The numerical toolchain is not installed or not working; the message says how to fix it."""
