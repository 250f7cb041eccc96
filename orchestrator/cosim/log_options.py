"""The choices a run's log offers (``[logging]`` and the run options): constants only, read by
the command line before it imports the logger."""

# how Float64 outputs are logged: exactly, or rounded to float32 (docs/orchestrator.md)
PRECISIONS = ("single", "double")
# the MCAP chunk compressions the Foxglove SDK writes (docs/orchestrator.md, "What it costs")
COMPRESSIONS = ("zstd", "lz4", "none")
# message log times: the wall clock at the run's start plus simulated time, or simulated time
TIME_BASES = ("wall", "sim")
LIVE_PORT = 8765  # the Foxglove WebSocket default
