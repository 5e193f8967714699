"""One module per `stviz` subcommand; each defines `register(subparsers)`, whose
parser sets `func` (args -> exit code)."""
