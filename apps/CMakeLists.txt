# The `fast` command (added with its first subcommand).
