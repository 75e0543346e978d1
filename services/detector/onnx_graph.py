"""ONNX graphs made runnable before OpenCV DNN reads them: Ultralytics' fp16 (`half=True`)
exports list their nodes out of topological order, which onnx.checker rejects and OpenCV fails on
at every frame ("unknown input ... of node ..."); a stable topological sort fixes them."""

import collections
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # onnx is imported where a graph is sorted: a service that runs none never pays for it
    import onnx


def topologically_sorted(model: "onnx.ModelProto") -> tuple["onnx.ModelProto", bool]:
    """(the model with its graph's nodes in topological order, whether they had to move); nodes
    keep their order where the graph allows (Kahn's algorithm, by original index). ValueError
    when the graph has a cycle, or reads or outputs a value nothing produces."""
    graph = model.graph
    available = {i.name for i in graph.input} | {i.name for i in graph.initializer} | {""}
    producers = {out: n for n, node in enumerate(graph.node) for out in node.output}
    needs: list[set[int]] = []
    for node in graph.node:
        missing = [name for name in node.input if name not in available and name not in producers]
        if missing:
            raise ValueError(
                f"node {node.name or node.op_type} reads {missing[0]!r}, which nothing in the graph produces"
            )
        needs.append({producers[name] for name in node.input if name in producers})
    for output in graph.output:
        if output.name not in available and output.name not in producers:
            raise ValueError(f"the graph's output {output.name!r} is produced by nothing in the graph")
    users = collections.defaultdict(list)
    for n, required in enumerate(needs):
        for m in required:
            users[m].append(n)
    waiting = [len(required) for required in needs]
    ready = [n for n, count in enumerate(waiting) if count == 0]
    order = []
    while ready:
        ready.sort()
        n = ready.pop(0)
        order.append(n)
        for user in users[n]:
            waiting[user] -= 1
            if waiting[user] == 0:
                ready.append(user)
    if len(order) != len(graph.node):
        raise ValueError("the graph has a cycle: it cannot be put in topological order")
    if order == list(range(len(graph.node))):
        return model, False
    nodes = [graph.node[n] for n in order]
    import onnx

    sorted_model = onnx.ModelProto()
    sorted_model.CopyFrom(model)
    del sorted_model.graph.node[:]
    sorted_model.graph.node.extend(nodes)
    return sorted_model, True
