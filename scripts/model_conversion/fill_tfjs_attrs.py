"""Fills into a TF.js graph model's JSON the node attributes that current TensorFlow op definitions
require and that older TF.js converters left out (MB3-CenterNet: _FusedConv2D's TArgs, TopKV2's
index_type and Tk), so that tf2onnx can import the graph. Run with the conversion environment's
python (TensorFlow): fill_tfjs_attrs.py IN.json OUT.json"""

import json
import sys

from tensorflow.python.framework import dtypes, op_def_registry


def filled_attributes(node: dict) -> list[str]:
    """Adds the missing attributes of one node; the names of those it added."""
    op_def = op_def_registry.get(node["op"])
    if op_def is None:
        return []
    attributes = node.setdefault("attr", {})
    added = []
    for attribute in op_def.attr:
        if attribute.name in attributes:
            continue
        if attribute.type == "list(type)" and not attribute.HasField("default_value"):
            count = int(attributes.get("num_args", {}).get("i", 1))  # one T per extra fused argument
            attributes[attribute.name] = {"list": {"type": [attributes["T"]["type"]] * count}}
        elif attribute.type == "type" and attribute.HasField("default_value"):
            dtype = dtypes.as_dtype(attribute.default_value.type)
            attributes[attribute.name] = {"type": "DT_" + dtype.name.upper()}
        elif attribute.type == "type":
            attributes[attribute.name] = {"type": "DT_INT32"}
        else:
            continue
        added.append(attribute.name)
    return added


def main(source: str, destination: str) -> None:
    graph = json.loads(open(source).read())
    counts: dict[str, int] = {}
    for node in graph["modelTopology"]["node"]:
        for name in filled_attributes(node):
            key = f"{node['op']}.{name}"
            counts[key] = counts.get(key, 0) + 1
    with open(destination, "w") as out:
        json.dump(graph, out)
    print("filled attributes:", ", ".join(f"{k} x{v}" for k, v in sorted(counts.items())) or "none")


if __name__ == "__main__":
    main(*sys.argv[1:3])
