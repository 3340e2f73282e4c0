"""Process helpers for tests that start servers in subprocesses."""

from pathlib import Path


def children(pid: int) -> list[int]:
    """PIDs whose parent is ``pid`` (from /proc)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def served_address(proc, timeout_s: float):
    """The http://127.0.0.1:PORT/ address a viewer subprocess prints first, and its port.

    Bounded wait (imports and the scene take a few seconds); on failure the
    assertion shows what the process printed.
    """
    import re
    import select

    ready, _, _ = select.select([proc.stdout], [], [], timeout_s)
    line = proc.stdout.readline() if ready else ""
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
    return m.group(0), int(m.group(1))
