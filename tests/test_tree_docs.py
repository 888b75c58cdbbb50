"""docs/spec.md's examples of `type: tree`, `type: urdf` and `payload` build (issue 24)."""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import tot

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```yaml\n(.*?)```", (ROOT / "docs" / "spec.md").read_text(), re.S)


def _block(marker):
    (text,) = [b for b in BLOCKS if marker in b]
    return yaml.safe_load(text)


def test_tree_example():
    d = {"name": "doc", "gravity": [0, -9.81, 0], **_block("type: tree"),
         "anchors": [{"name": "A", "position": [0, 0.1, 0]}], "tendon_defaults": {"f_y": 100},
         "tendons": [{"name": "s", "nodes": ["A", "arm.upper.eye"]},
                     {"name": "p", "pulleys": [{"joint": "arm.elbow", "radius": 0.02}]}]}
    model = tot.Problem.from_dict(d).model
    assert model.coords == ("arm.shoulder", "arm.elbow")
    P = model.node_positions([0.0, np.pi / 2])
    np.testing.assert_allclose(P["arm.fore.tip"], [0.3, 0.25, 0], atol=1e-15)
    np.testing.assert_allclose(model.eval("G", [0.0, 0.0])[:, 1], [0, 0.02])


def test_urdf_example(tmp_path):
    pytest.importorskip("yourdfpy")
    (tmp_path / "robots").mkdir()
    shutil.copy(ROOT / "tests" / "data" / "two_link_arm.urdf", tmp_path / "robots")
    d = {"name": "doc", "gravity": [0, 0, -9.81], **_block("type: urdf"), "tendon_defaults": {"f_y": 100}}
    model = tot.Problem.from_dict(d, base_dir=tmp_path).model
    assert model.coords == ("arm.shoulder", "arm.elbow")
    np.testing.assert_allclose(model.node_positions([0.0, 0.0])["arm.l2.tip"], [7.0, 0, 0])


def test_payload_example():
    d = yaml.safe_load((ROOT / "problems" / "three_link_lift.yaml").read_text())
    spec = tot.Problem.from_dict({**d, **_block("payload:")}).spec
    assert spec.payload.node == "arm.l3.tip" and spec.payload.mass == 1.0
