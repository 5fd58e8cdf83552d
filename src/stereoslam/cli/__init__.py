"""The `stereoslam` command. Each module here that defines register(app) adds its subcommands."""
