"""The documented ranges of the numbers a user can ask navreach for.

Each bounds the work one command can be asked to do, so that a typo (an extra zero) or a
hostile file ends in a one-line error instead of hours of computing or an overflow.  The
command line checks its options against them (a usage error, exit 2) and the library
checks the same values (a navreach error).  Scenario files have bounds of their own in
:mod:`navreach.scenario` (size, nesting, magnitude of numbers).
"""

from __future__ import annotations

__all__ = ["MAX_SEED", "MAX_STEPS", "MAX_STRIDES", "MAX_SWEEP_ROWS", "MAX_TRIALS", "MAX_WORKERS"]

#: The largest step bound ``K`` (``max_steps``, ``--max-steps``).  The bundled scenarios
#: use 20; each step is at least one union of polytopes, computed and stored.
MAX_STEPS: int = 10_000

#: The most Monte Carlo trials of one ``simulate --trials`` (each a run of up to K + 10
#: strides; 10^7 trials of the gap take hours).
MAX_TRIALS: int = 10_000_000

#: The longest run (``simulate --steps``), in strides.
MAX_STRIDES: int = 1_000_000

#: The largest seed (``--seed``): a 64-bit unsigned integer.
MAX_SEED: int = 2**64 - 1

#: The most scenarios (rows) of one study (``navreach sweep``): every scenario's text is
#: generated and validated before the first is computed, about a millisecond each, and
#: the table is rewritten whole with every batch of rows.
MAX_SWEEP_ROWS: int = 100_000

#: The most local worker processes of ``navreach sweep --workers``.
MAX_WORKERS: int = 1024
