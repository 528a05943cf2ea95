"""The JSON Schemas committed under docs/schemas are the ones the codec generates.

Regenerate on purpose with: for k in plan_request trajectory; do cosim schema $k > docs/schemas/$k.schema.json; done
"""

import json
from pathlib import Path

import pytest

from v2x.codec import json_schema

DOCS = Path(__file__).resolve().parents[1] / "docs" / "schemas"


@pytest.mark.parametrize("kind", ["plan_request", "trajectory"])
def test_committed_schema_is_current(kind):
    committed = json.loads((DOCS / f"{kind}.schema.json").read_text())
    assert committed == json.loads(json.dumps(json_schema(kind)))
