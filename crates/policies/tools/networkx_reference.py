#!/usr/bin/env python3
"""networkx's Louvain modularity on a graph written by `examples/export_planted.rs`.

Usage: python3 networkx_reference.py GRAPH.txt [SEEDS]   (needs `pip install networkx`)
A one-off reference for the benchmark report; not part of the build or the tests.
"""
import sys
import time

import networkx as nx


def main() -> None:
    path = sys.argv[1]
    seeds = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    graph = nx.Graph()
    with open(path) as f:
        header = f.readline().split()
        graph.add_nodes_from(range(int(header[2])))
        for line in f:
            u, v, w = line.split()
            graph.add_edge(int(u), int(v), weight=float(w))
    print(f"{graph.number_of_nodes()} nodes, {graph.number_of_edges()} edges")
    for seed in range(seeds):
        start = time.perf_counter()
        communities = nx.community.louvain_communities(graph, weight="weight", seed=seed)
        elapsed = time.perf_counter() - start
        q = nx.community.modularity(graph, communities, weight="weight")
        print(f"networkx {nx.__version__} seed {seed}: modularity {q:.6f}, "
              f"{len(communities)} communities, {elapsed:.1f} s")


if __name__ == "__main__":
    main()
