"""External whole-body tracking policies (TWIST2, holosoma) adapted to our Controller interface and simulation."""
