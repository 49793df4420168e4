"""The cell loader and the task parser fuzzed (hypothesis draws the mutations' seed): every
mutated shipped file loads, or is refused with `file:line:col: message` on every line, fast;
nothing escapes as another exception. A bounded budget for CI; `benchmarks/fuzz.py` runs
the campaign (10 000 inputs and more)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from robline_fuzz import FILES, LOCATED, ROOT, load_one, mutate

#: inputs per run in CI (about 3 ms each) and the time one may take [s]
EXAMPLES = 300
LIMIT_S = 2.0


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,  # the same inputs on every run (CI); benchmarks/fuzz.py explores
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(seed=st.integers(0, 2**32 - 1), which=st.sampled_from(FILES))
def test_a_mutated_file_loads_or_is_refused_at_a_position(seed: int, which: str) -> None:
    text, kinds = mutate((ROOT / which).read_text(), np.random.default_rng(seed))
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        outcome, message = load_one(which, text, Path(d))
        took = time.perf_counter() - t0
    assert outcome != "traceback", (kinds, message)
    assert took < LIMIT_S, (kinds, took)
    if outcome == "refused":
        assert all(LOCATED.match(line) for line in message.splitlines()), (kinds, message)
        assert len(message) < 400 * max(1, message.count("\n") + 1), (kinds, message[:200])
