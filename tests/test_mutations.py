"""The mutation script (benchmarks/mutations.py): its list applies to the current source,
and a mutant is reported caught by the tests that cover it and as surviving tests that do
not."""

import dataclasses

import pytest

from benchmarks import mutations


def test_every_mutation_applies_once_to_the_current_source():
    names = [m.name for m in mutations.MUTATIONS]
    assert len(names) == len(set(names))
    for m in mutations.MUTATIONS:
        text = mutations.mutated_text(mutations.ROOT, m)  # raises unless `old` occurs once
        assert text != (mutations.ROOT / m.path).read_text()
        for test in m.tests:
            assert (mutations.ROOT / test.split("::")[0]).is_file(), (m.name, test)


def test_a_stale_mutation_is_refused_with_its_name(tmp_path, capsys):
    stale = dataclasses.replace(mutations.MUTATIONS[0], old="no such text in the file")
    with pytest.raises(ValueError, match="slip-saturation-halved.*0 times"):
        mutations.mutated_text(mutations.ROOT, stale)
    with pytest.raises(SystemExit) as exc:
        mutations.main(["--only", "no-such-mutation"])
    assert exc.value.code == 2
    assert "unknown mutation(s) no-such-mutation" in capsys.readouterr().err


def test_a_mutant_is_caught_by_its_tests_and_survives_unrelated_ones():
    """The clip of the lag's force removed: the tire-lag tests fail on the copy (caught),
    the vector-math tests, which never reach it, pass (SURVIVED); the checkout is left as
    it was."""
    clip = next(m for m in mutations.MUTATIONS if m.name == "lag-force-unclipped")
    before = (mutations.ROOT / clip.path).read_text()
    outcome, detail, _ = mutations.run(clip, full=False, jobs=1)
    assert outcome == "caught"
    assert detail.startswith("tests/test_tire_lag.py::test_spring_and_damping_are_clipped")
    unrelated = dataclasses.replace(clip, tests=("tests/test_vmath.py",))
    assert mutations.run(unrelated, full=False, jobs=1)[0] == "SURVIVED"
    assert (mutations.ROOT / clip.path).read_text() == before
