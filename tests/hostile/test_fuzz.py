"""Hypothesis-driven byte mutation of valid usda/usdc/usdz files over ``open_stage`` and
``check_file`` (read in a child process, see :mod:`fuzzing`).  Short and derandomized
in CI; ``bench/fuzz_read.py`` runs the same target for longer with fresh randomness."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .fuzzing import KINDS, IsolatedReader, mutate, problems, seeds

EXAMPLES = 400
_numbers = itertools.count()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    return folder, seeds(folder / "seeds")


@pytest.fixture(scope="module")
def reader():
    isolated = IsolatedReader()
    yield isolated
    isolated.close()


operations = st.lists(
    st.tuples(st.sampled_from(KINDS), st.floats(0, 1, exclude_max=True), st.integers(0, 255)), min_size=1, max_size=4
)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(seed=st.sampled_from(["seed.usda", "seed.usdc", "seed.usdz"]), ops=operations)
def test_mutated_files_are_reported_never_crash(corpus, reader, seed, ops):
    folder, originals = corpus
    data = mutate(originals[seed], ops)
    path = folder / f"case{next(_numbers)}{seed[4:]}"  # a new name each time: no layer cached by path
    path.write_bytes(data)
    outcome = reader.read(path)
    assert problems(outcome, data, path.read_bytes()) == [], (seed, ops, outcome)
    path.unlink()


#: Mutations fuzzing found, with the start of the error each must give (None: no
#: error, some findings): crate files that open, whose values then raise
#: Tf.ErrorException while being read (multi-line "internal errors" before check_file
#: named them corrupt); ``tokeo[] xformOpOrder`` (a value of an unknown type, which
#: read_op_stack tried to iterate); op attributes whose value is of another type or
#: shape than declared (a scalar translate, a 2x2 transform, a Payload where a matrix
#: should be: "internal errors" from the op math); an xformOpOrder token whose bytes
#: are not UTF-8 (a UnicodeDecodeError, now an unknown-op-token finding).
CORRUPT = "corrupt data met while reading it: "
FOUND = [
    ("seed.usdc", [("flip", 0.50703522462452, 124)], CORRUPT),
    ("seed.usdc", [("flip", 0.49867232912628656, 12), ("ff-run", 0.34919697940421335, 15)], CORRUPT),
    ("seed.usda", [("flip", 0.4453125, 0)], None),
    ("seed.usdz", [("flip", 0.5323629145280534, 28)], CORRUPT + "/World.xformOp:translate holds a value of shape ()"),
    ("seed.usdc", [("flip", 0.7870280601118396, 17)], CORRUPT + "/World/Child.xformOp:transform holds a value of shape (2, 2)"),
    ("seed.usdz", [("zero-run", 0.39686750925891534, 247), ("flip", 0.7598994094758956, 245)],
     CORRUPT + "/World/Child.xformOp:transform holds a Payload value"),
    ("seed.usdc", [("ff-run", 0.6824870969893998, 5)], None),
]


@pytest.mark.parametrize(("seed", "ops", "error"), FOUND)
def test_cases_found_by_the_long_run(corpus, reader, seed, ops, error):
    folder, originals = corpus
    data = mutate(originals[seed], ops)
    path = folder / f"found{next(_numbers)}{seed[4:]}"
    path.write_bytes(data)
    outcome = reader.read(path)
    assert problems(outcome, data, path.read_bytes()) == [], outcome
    if error is not None:
        assert outcome["error"].startswith(error), outcome
    else:
        assert outcome["error"] is None and outcome["findings"] > 0, outcome


def test_the_seeds_themselves_read_cleanly(corpus, reader):
    folder, originals = corpus
    for name in originals:
        outcome = reader.read(folder / "seeds" / name)
        assert outcome["open"] == "ok" and outcome["error"] is None and outcome["findings"] > 0, (name, outcome)
