"""Large instance files read fast: orjson first (json where it refuses), and the flow list by columns."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from milp_topo.core.instance import flow_values
from milp_topo.core.instance.files import load_json
from milp_topo.errors import InstanceError


def _lookup(index):
    def lookup(node, where):
        if node not in index:
            raise InstanceError("f.json", where, f"unknown node {node!r}")
        return index[node]

    return lookup


@pytest.mark.parametrize("seed", range(6))
def test_the_columns_equal_the_checked_loop(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 30))
    ids = [f"r{k}" for k in range(n)] if seed % 2 else list(range(n))
    index = {v: k for k, v in enumerate(ids)}
    pairs = [(a, b) for a in range(n) for b in range(n) if a != b and rng.random() < 0.5]
    rates = [int(rng.integers(1, 9)) if rng.random() < 0.3 else float(rng.random()) for _ in pairs]
    raw = [{"source": ids[a], "target": ids[b], "rate": r} for (a, b), r in zip(pairs, rates, strict=True)]
    plain = flow_values._plain_flow_columns(raw, index)
    checked = flow_values._checked_flow_columns(raw, "f.json", index, _lookup(index))
    assert plain is not None
    for x, y in zip(plain, checked, strict=True):
        assert np.array_equal(x, y) and x.dtype == y.dtype


@pytest.mark.parametrize(
    ("entry", "where"),
    [
        ({"source": 0, "target": 1, "rate": True}, "flows[1].rate"),
        ({"source": 0, "target": 1, "rate": "2"}, "flows[1].rate"),
        ({"source": 0, "target": 9, "rate": 1.0}, "flows[1].target"),
        ({"source": 0, "target": 1}, "flows[1].rate"),
        ({"source": 0, "target": 1, "rate": 1.0, "note": 1}, "flows[1].note"),
    ],
)
def test_an_odd_entry_leaves_the_columns_and_is_named(entry, where):
    index = {0: 0, 1: 1, 2: 2}
    raw = [{"source": 1, "target": 2, "rate": 1.0}, entry]
    assert flow_values._plain_flow_columns(raw, index) is None
    with pytest.raises(InstanceError) as err:
        flow_values.flow_list_field(raw, 3, "f.json", index, _lookup(index))
    assert where in str(err.value)


def test_an_id_of_another_type_leaves_the_columns():
    """``0.0`` finds node ``0`` in a dict; the columns leave such ids to the checked loop's own lookup."""
    raw = [{"source": 1, "target": 2, "rate": 1.0}, {"source": 0.0, "target": 1, "rate": 1.0}]
    assert flow_values._plain_flow_columns(raw, {0: 0, 1: 1, 2: 2}) is None


def test_what_orjson_refuses_json_still_reads(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"a": NaN, "b": 123456789012345678901234567890, "c": [1, 2.5]}')
    data = load_json(path)
    assert math.isnan(data["a"]) and data["b"] == 123456789012345678901234567890 and data["c"] == [1, 2.5]


def test_orjson_reads_what_json_reads(tmp_path):
    doc = {"nodes": [0, "a", -1], "x": [1e-300, 0.1, 2.0**60, -0.0], "s": "é\u2028", "d": {"k": None, "t": True}}
    path = tmp_path / "y.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert load_json(path) == json.loads(path.read_text(encoding="utf-8"))
    path.write_text("  \n ")
    with pytest.raises(InstanceError, match="empty file"):
        load_json(path)
    path.write_text('{"a": 1,}')
    with pytest.raises(InstanceError, match="not valid JSON: .* at line 1 column"):
        load_json(path)
