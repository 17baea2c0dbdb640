"""Benchmarks of the observer core and of the ROS 2 graph; each prints a markdown table.

    los_bench_observer   time per fused step of the observer core, N = 1..16 sensors
    los_bench_latency    detection -> robot/cmd wall-clock latency through the graph, and the floor
    los_bench_rate       the highest sim-clock rate at which 6.4 runs with no late command
    los_bench_scale      K independent groups in one graph: capture, CPU per node, latency

``stats`` holds the pure helpers (percentiles, growth fit, rate search), ``common`` the
``los_graph`` runner shared by the benchmarks; the machine header and the markdown tables are
``los_observer.reporting`` (shared with the evaluation commands).
"""
