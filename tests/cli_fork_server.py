"""Runs many ``ej-drake`` commands, each in a process of its own, without paying the
package's import (about 2 s a command) each time: this process imports ej_drake
once, then forks one child per command. The child becomes the installed console
script: it runs ``sys.exit(main())`` at the top level of this file with
``sys.argv`` set, so an uncaught exception prints a Traceback and exits 1, atexit
handlers run at exit and the exit code, stdout and stderr are the command's own.

Protocol (tests/test_bad_input.py): one JSON object a line on stdin, ``{"argv":
[...], "cwd": ..., "stdout": file, "stderr": file, "timeout": s}``; for each, one
JSON line on stdout, ``{"code": exit code (negative: signal), "timeout": bool}``.
Run with ``python cli_fork_server.py PATH_OF_THE_INSTALLED_COMMAND``.
"""

import gc
import json
import os
import re
import signal
import sys
import time

import ej_drake.scenario  # noqa: F401  (the import the commands share)
from ej_drake.cli.main import main

# What the commands share beyond the import, done once here: the numba kernels of
# a short closed-loop run loaded from their cache (or compiled), and the modules
# that ``main`` imports for its subcommands. A child then starts where a process
# that has run once is; its command, output and exit code are its own.
gc.disable()
_loaded = ej_drake.scenario.load_scenario("single_joint_step")
ej_drake.scenario.simulate(ej_drake.scenario.build_scenario(_loaded, duration=0.01), 0.01)
del _loaded
import ej_drake.report.reproduce  # noqa: E402,F401

gc.enable()
gc.collect()
gc.freeze()  # a child's collections (and its exit) skip the objects inherited here

command_path = sys.argv[1]
case = None
for line in sys.stdin:
    case = json.loads(line)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        break
    deadline = time.monotonic() + case["timeout"]
    timed_out = False
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            _, status = os.waitpid(pid, 0)
            timed_out = True
            break
        time.sleep(0.01)
    code = os.waitstatus_to_exitcode(status)
    print(json.dumps({"code": code, "timeout": timed_out}), flush=True)
else:
    sys.exit(0)

# The child: the installed command, as its console script runs it.
devnull = os.open(os.devnull, os.O_RDONLY)
os.dup2(devnull, 0)
sys.stdin = open(os.devnull)
for fd, name in ((1, "stdout"), (2, "stderr")):
    out = os.open(case[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(out, fd)
    os.close(out)
os.chdir(case["cwd"])
sys.argv = [re.sub(r"(-script\.pyw|\.exe)?$", "", command_path), *case["argv"]]
sys.exit(main())
