"""``python -m safety "reason"`` presses the stop button of the running controller."""

import sys

from safety.stop_hook import main

sys.exit(main())
