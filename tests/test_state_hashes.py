"""benchmarks.state_hashes: the digests that show a restructuring left behaviour unchanged."""

import json

from benchmarks import state_hashes


def test_digests_repeat_and_check_tells_a_changed_one_apart(tmp_path, capsys):
    first = tmp_path / "first.json"
    assert state_hashes.main(["--steps", "5", "--json", str(first)]) == 0
    # a second run in the same process gives the same bits: nothing leaks between runs
    assert state_hashes.main(["--steps", "5", "--check", str(first)]) == 0
    digests = json.loads(first.read_text())
    assert len(digests) == len(state_hashes.CONFIGURATIONS)
    label = next(iter(digests))
    digests[label] = "0" * 64
    changed = tmp_path / "changed.json"
    changed.write_text(json.dumps(digests))
    capsys.readouterr()
    assert state_hashes.main(["--steps", "5", "--check", str(changed)]) == 1
    assert f"differs: {label}" in capsys.readouterr().err


def test_the_digest_sees_one_more_step():
    # an independent route to "the digest covers every step": a longer run differs
    one = state_hashes.digests(3)
    two = state_hashes.digests(4)
    assert all(one[k] != two[k] for k in one)
