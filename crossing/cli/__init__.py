"""Command line: ``crossing plan|check|simulate|bench|problems|design|sweep|animate ...``.

Thin: parse, call the API, report. Where things are:

- :mod:`crossing.cli.parser`: argparse, every verb and every flag (``build_parser``).
- :mod:`crossing.cli.run`: :func:`main`, the dispatch table ``VERBS`` (verb -> module
  and ``cmd_<verb>``), the mapping of errors to exit codes, SIGTERM.
- :mod:`crossing.cli.outputs`: the output files of each verb (``OUTPUT_FILES``),
  checked before any work, and written all or none.
- One module per verb with a body here: :mod:`~crossing.cli.plan`,
  :mod:`~crossing.cli.check`, :mod:`~crossing.cli.simulate`, :mod:`~crossing.cli.design`,
  :mod:`~crossing.cli.animate`;
  :mod:`~crossing.cli.delegates` holds ``bench``, ``problems`` and ``sweep``, whose work
  lives elsewhere (``benchmarks.suite``, the ``problems`` registry,
  :mod:`crossing.sweep.command`).

How a verb flows: ``main(argv)`` parses -> ``run_verb`` refuses outputs that cannot be
written (``check_outputs``) -> imports the verb's module and runs ``cmd_<verb>(args)``,
which imports the heavy modules it needs, calls the library, prints, writes -> its
return value is the exit code; a ``CrossingError``, ``OSError``, signal or bug that
escapes becomes one line on stderr and its exit code in ``main``. Importing this package
imports no numpy (start-up of ``crossing problems`` is a benchmarked target).

Exit codes: 0 success; 1 the method ran but produced no valid trajectory (refused law,
infeasible NLP: nothing written); 2 misuse (bad problem, unreachable pose, a file that
cannot be written ...), with a one-line message naming the problem and the fix; 3 an
internal error (a bug: one line asking for a report; ``CROSSING_DEBUG=1`` shows the
traceback); 130 interrupted (Ctrl-C), 143 terminated (SIGTERM). Outputs are written
atomically (:mod:`crossing.files`): all of them or none, never a partial file.

A new verb: its parser in :mod:`~crossing.cli.parser`, its ``cmd_<verb>`` in a module
of its own, its entry in ``VERBS``, and its output-file flags in ``OUTPUT_FILES``.
"""

from __future__ import annotations

from crossing.cli.run import DEBUG_ENV, Terminated, main

__all__ = ["DEBUG_ENV", "Terminated", "main"]
