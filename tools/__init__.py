"""The user's commands: the ``vecu`` entry point and one module per subcommand."""
