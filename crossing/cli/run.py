"""The ``crossing`` process: argv -> verb -> exit code, whatever happens in between.

:func:`main` parses (:mod:`crossing.cli.parser`), :func:`run_verb` checks the outputs
(:func:`crossing.cli.outputs.check_outputs`) and runs the verb's ``cmd_<verb>`` (looked
up in :data:`VERBS` and imported only then), and :func:`main` maps what escapes to an
exit code with one line on stderr: :class:`~crossing.errors.CrossingError` 2 (plus the
``--set`` flag that sets the key it names), ``OSError`` 2, SIGTERM 143, Ctrl-C 130, any
other exception 3 (a bug; ``CROSSING_DEBUG=1`` shows the traceback). Never a traceback.

Python warnings raised while a verb runs (numpy's ``RuntimeWarning: overflow``, a
:class:`~crossing.loaders.inertia.ModelWarning` ...) are held back: printed after the verb when
it runs to its end (exit 0 or 1), dropped when it is refused or fails (exit 2, 3, 130,
143), so that the one-line error is the only line.
"""

from __future__ import annotations

import os
import signal
import sys
import warnings
from collections.abc import Sequence

from crossing.cli.outputs import check_outputs
from crossing.cli.parser import build_parser
from crossing.errors import CrossingError

DEBUG_ENV = "CROSSING_DEBUG"
"""Set this environment variable to 1 to see the traceback of an internal error."""

VERBS = {
    "plan": ("crossing.cli.plan", "cmd_plan"),
    "check": ("crossing.cli.check", "cmd_check"),
    "simulate": ("crossing.cli.simulate", "cmd_simulate"),
    "bench": ("crossing.cli.delegates", "cmd_bench"),
    "problems": ("crossing.cli.delegates", "cmd_problems"),
    "design": ("crossing.cli.design", "cmd_design"),
    "sweep": ("crossing.cli.delegates", "cmd_sweep"),
    "map": ("crossing.cli.map", "cmd_map"),
    "animate": ("crossing.cli.animate", "cmd_animate"),
    "robust": ("crossing.cli.robust", "cmd_robust"),
    "export": ("crossing.cli.export", "cmd_export"),
    "cycle": ("crossing.cli.cycle", "cmd_cycle"),
}
"""Per verb, the module and the function ``(args) -> exit code`` that runs it. The
module is imported when its verb runs, so that a verb never pays another's imports."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` (temporary files) runs."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised in a subprocess test
    raise Terminated()


def _with_flag(e: CrossingError, given: Sequence[str] = ()) -> str:
    """The library's one-line message, plus the CLI flag that sets the key it names.

    No hint when the key came from a ``--set`` (the user used the flag already) or is
    unknown (the message lists the valid keys).
    """
    msg = " ".join(str(e).split())
    key = e.data.get("key")
    set_keys = {str(o).split("=", 1)[0].strip() for o in given}
    if (
        isinstance(key, str)
        and "." in key
        and key not in set_keys
        and "--set" not in msg
        and "unknown" not in msg  # the message lists the valid keys
    ):
        msg += f" (in the problem file, or override it with --set {key}=...)"
    return msg


def _internal_error(e: BaseException) -> int:
    if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        import traceback

        traceback.print_exception(e, file=sys.stderr)
    first = " ".join(str(e).split())[:200]
    print(
        f"crossing: internal error ({type(e).__name__}: {first}); this is a bug, please "
        f"report it with the command line (set {DEBUG_ENV}=1 for the traceback)",
        file=sys.stderr,
    )
    return 3


def _show(caught: list[warnings.WarningMessage]) -> None:
    """Print the warnings a verb raised, as Python would have, once it has run."""
    for w in caught:
        warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)


def run_verb(args) -> int:
    """Check the outputs of the parsed ``args``, then run their verb; the exit code."""
    check_outputs(args)
    module, name = VERBS[args.verb]
    __import__(module)  # lazily: `crossing problems` never imports the planner's CLI
    return getattr(sys.modules[module], name)(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crossing`` command; returns the exit code."""
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (tests calling main() from a thread)
        previous = None
    args = None
    try:
        args = build_parser().parse_args(argv)
        with warnings.catch_warnings(record=True) as caught:
            code = run_verb(args)
        _show(caught)  # the verb ran: its warnings follow its output
        return code
    except CrossingError as e:
        given = getattr(args, "overrides", None) or ()
        print(f"crossing: error: {_with_flag(e, given)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed by the reader (crossing problems | head)
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 0
    except OSError as e:  # a file that cannot be read or written after all
        name = e.filename or e.filename2 or "(file not named by the system)"
        print(f"crossing: error: {name}: {e.strerror or e}", file=sys.stderr)
        return 2
    except Terminated:
        print("crossing: terminated (SIGTERM); no partial file left", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("crossing: interrupted; no partial file left", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except Exception as e:  # noqa: BLE001 - the last line of defence: no traceback
        return _internal_error(e)
    finally:
        if previous is not None:
            try:
                signal.signal(signal.SIGTERM, previous)
            except (ValueError, TypeError):
                pass
