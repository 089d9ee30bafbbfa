"""The sweep's progress line: redrawn in place on a terminal, plain lines at intervals in a log file."""
from __future__ import annotations

import io
import os

from modelgen.sweep import run as sweep_run


def runner(stream) -> sweep_run._Runner:
    progress = sweep_run._Runner(None, None, sweep_run.Settings("out"), 2, stream, external=False)
    progress.total, progress.done, progress.failed = 10, 3, 1
    return progress


def test_off_a_terminal_the_progress_is_a_plain_line_at_intervals():
    log = io.StringIO()
    progress = runner(log)
    for _ in range(50):
        progress.show()
    assert log.getvalue().count("\n") == 1 and "\r" not in log.getvalue()
    progress.shown -= sweep_run.PLAIN_EVERY_S
    progress.done = 4
    progress.show()
    progress.show(final=True)
    lines = log.getvalue().splitlines()
    assert [line.split("]")[1].split(",")[0] for line in lines] == [" 3/10 done", " 4/10 done", " 4/10 done"]
    assert "\r" not in log.getvalue()


def test_on_a_terminal_the_progress_line_is_redrawn():
    main, secondary = os.openpty()
    with os.fdopen(secondary, "w") as terminal:
        progress = runner(terminal)
        progress.show()
        progress.shown -= 1.0
        progress.show(final=True)
    chunks = []
    while True:   # to the end: once the other side is closed, Linux answers EIO
        try:
            chunk = os.read(main, 4096)
        except OSError:
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(main)
    written = b"".join(chunks).decode()
    assert written.count("\r[") == 2 and "3/10 done" in written
