"""The longest episode any part of the stack runs, replays or is configured for (config.py,
sort/config.py, `lwr run --duration`, tools/replay.py): kept here, with no imports, so the CLI's
option types read it without loading the stack."""

MAX_EPISODE_S = 3600.0  # s of simulated time: an hour, far past any sweep or sort, and still an end
