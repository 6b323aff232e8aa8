"""Ctrl-C during a native section (a CasADi build) ends the process at once."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from crossing.interrupt import native_section

ROOT = str(Path(__file__).resolve().parents[1])


def test_handler_is_default_inside_and_restored_after():
    before = signal.getsignal(signal.SIGINT)
    with native_section():
        assert signal.getsignal(signal.SIGINT) is signal.SIG_DFL
    assert signal.getsignal(signal.SIGINT) is before


def test_no_op_outside_the_main_thread():
    seen = []

    def run():
        with native_section():
            seen.append(signal.getsignal(signal.SIGINT))

    t = threading.Thread(target=run)
    t.start()
    t.join()
    assert seen == [signal.getsignal(signal.SIGINT)]


def test_sigint_in_a_native_call_ends_the_process_at_once():
    # a 30 s native call (no bytecode runs, so Python's own handler would wait for it)
    code = (
        "import ctypes, sys\n"
        "from crossing.interrupt import native_section\n"
        "libc = ctypes.CDLL(None)\n"
        "with native_section():\n"
        "    print('in', flush=True)\n"
        "    libc.sleep(30)\n"
    )
    env = {**os.environ, "PYTHONPATH": ROOT + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=env, text=True)
    assert p.stdout.readline().strip() == "in"
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=10)
    assert rc == -signal.SIGINT and time.monotonic() - t0 < 5
