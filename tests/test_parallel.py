"""Work that splits, on Dask distributed: where it runs, and that the result does not depend on it."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conftest import sample_room, settings
from orthobim.errors import ParamsError
from orthobim.parallel import Parallel, map_parts, where_to_run
from orthobim.spaces import ParseSpaces, graph_to_json, parse_spaces


def _square(x):
    return x * x


def test_where_the_parts_run():
    local = settings(Parallel, scheduler="local", workers=2, min_points=1000)
    assert where_to_run(local, n_parts=2, n_points=1000) == "local"
    assert where_to_run(local, n_parts=2, n_points=999) == "process"  # too little work for a cluster
    assert where_to_run(local, n_parts=1, n_points=10**9) == "process"  # nothing to split
    assert where_to_run(settings(Parallel, scheduler="none", min_points=0), 5, 10**9) == "process"
    remote = settings(Parallel, scheduler="tcp://10.0.0.5:8786", min_points=0)
    assert where_to_run(remote, 2, 1) == "tcp://10.0.0.5:8786"
    # in the process, map_parts is the list comprehension (no cluster is started)
    assert map_parts(_square, [1, 2, 3], settings=local, n_points=10) == [1, 4, 9]


def test_a_scheduler_that_is_not_one_is_refused():
    with pytest.raises(ParamsError, match=r"parallel.scheduler = 'tcp:/x': must be none, local, or a Dask scheduler address"):
        settings(Parallel, scheduler="tcp:/x")
    with pytest.raises(ParamsError, match=r"parallel.workers = -1"):
        settings(Parallel, workers=-1)


@pytest.fixture(scope="module")
def two_storeys():
    """Two storeys of different layouts: two rooms below, three above."""
    rng = np.random.default_rng(11)
    below = pd.concat([sample_room(rng, 0.0, 0.0, 3.9, 3.0, 2.8, space=0),
                       sample_room(rng, 4.1, 0.0, 8.0, 3.0, 2.8, space=1)], ignore_index=True)
    above = pd.concat([sample_room(rng, 0.0, 0.0, 2.9, 3.0, 2.8, space=0),
                       sample_room(rng, 3.1, 0.0, 5.4, 3.0, 2.8, space=1),
                       sample_room(rng, 5.6, 0.0, 8.0, 3.0, 2.8, space=2)], ignore_index=True)
    above["z"] += 3.5
    both = pd.concat([below.assign(storey=np.int16(0)), above.assign(storey=np.int16(1))], ignore_index=True)
    both["class"] = both["gt_class"]
    return both


def test_storeys_parsed_on_a_local_cluster_are_those_parsed_here(two_storeys, caplog):
    here = settings(ParseSpaces, min_points=100, parallel={"scheduler": "none"})
    cluster = settings(ParseSpaces, min_points=100, parallel={"scheduler": "local", "workers": 2, "min_points": 0})
    out_here, graph_here = parse_spaces(two_storeys, settings=here)
    with caplog.at_level("INFO", logger="orthobim.parallel"):
        out_cluster, graph_cluster = parse_spaces(two_storeys, settings=cluster)
    assert "2 storeys on a local Dask cluster of 2 worker processes" in caplog.text
    assert "storeys 2 of 2 done" in caplog.text
    assert graph_here.number_of_nodes() == 5  # the test sees real spaces, not an empty result
    pd.testing.assert_frame_equal(out_cluster, out_here)
    assert graph_to_json(graph_cluster) == graph_to_json(graph_here)
