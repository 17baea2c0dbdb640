"""rosbag2 (MCAP) bags of the graph: the pure store (``store``), playback timing
(``playback``), and the recorder and player nodes built on them."""
