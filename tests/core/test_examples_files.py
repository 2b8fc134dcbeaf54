"""The layered example files shipped in resources/ match the code that makes them."""

from pathlib import Path

import pytest

from StackMold.core import instances, planfile

EXAMPLES = Path(__file__).resolve().parents[2] / "resources" / "examples"


@pytest.mark.parametrize("name", sorted(instances.LAYERED_EXAMPLES))
def test_shipped_instance_is_current(name):
    text = (EXAMPLES / f"{name}.json").read_text()
    assert text == planfile.dumps(instances.LAYERED_EXAMPLES[name]())
    inst = planfile.loads(text)
    assert len(inst.layers) >= 4
