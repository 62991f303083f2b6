"""The repository's command line: the compiler's commands (itasc_spec.cli), the runtime's
(simulate, reproduce) and the benchmarks' (bench), registered through the compiler's hook."""

import sys

from benchmarks.step_latency import register as bench_command
from itasc_spec.cli import main
from runtime.cli import register as runtime_commands

if __name__ == "__main__":
    sys.exit(main(commands=(runtime_commands, bench_command)))
