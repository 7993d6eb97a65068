"""The ``epicycle`` command: the parser, the subcommands, exit codes and ``--json``; ``epicycle
compile``; the reproduction of the paper and its HTML report."""
