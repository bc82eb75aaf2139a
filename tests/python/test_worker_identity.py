"""Workers say who they are (issue 15, §2): the Python status table shows
their name, host and pid columns as the C command does."""

from conftest import footfall, pyfootfall
from footfall import Client


def test_status_tables_show_who_each_worker_is_as_c_does(farm):
    """The workers' name, host and pid columns, read the same by both."""
    def rows(run):
        lines = run(["status", "--server", farm.endpoint]).stdout.decode().splitlines()
        start = next(i for i, line in enumerate(lines) if line.startswith("worker "))
        return [line.split()[:4] for line in lines[start:] if line.strip()][:3]
    py, c = rows(pyfootfall), rows(footfall)
    assert py == c and py[0] == ["worker", "name", "host", "pid"], (py, c)
    with Client(farm.endpoint) as client:
        status = client.status()
    pids = {str(w.get("pid")) for w in status["workers"]}
    assert {row[3] for row in py[1:] if len(row) == 4} <= pids and py[1][1] == "-", py
