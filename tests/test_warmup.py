"""rover_gym.warmup: every part runs, and a process that warmed up once leaves nothing to
compile for the next one (numba's compile events, which a cache load does not send)."""

import json
import subprocess
import sys

from rover_gym import warmup

_RECORD = """
import json
from rover_gym import compiling, warmup
with compiling.CompileRecord() as record:
    seconds = warmup.warm_up()
print(json.dumps({"parts": list(seconds), "compiled": [e.name for e in record.ours()]}))
"""


def test_the_second_warm_up_compiles_nothing():
    runs = [
        subprocess.run([sys.executable, "-c", _RECORD], capture_output=True, text=True, check=True)
        for _ in range(2)
    ]
    first, second = (json.loads(r.stdout.splitlines()[-1]) for r in runs)
    assert first["parts"] == second["parts"] == [label for label, _ in warmup.PARTS]
    # all of the package's functions loaded from numba's cache (numba compiles helpers of
    # its own typed list in every process, which its cache does not keep)
    assert second["compiled"] == []
    assert runs[1].stderr == ""  # nothing compiled: no notice either


def test_quiet_prints_nothing_and_the_report_names_every_part(capsys):
    assert warmup.main(["--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert warmup.main([]) == 0
    lines = capsys.readouterr().out.splitlines()
    labels = [label for label, _ in warmup.PARTS]
    assert [line.split("  ")[1].strip() for line in lines[1:-1]] == labels
    assert lines[-1].split()[0] == "total"
