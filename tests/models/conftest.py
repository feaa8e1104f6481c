"""Keep ``pytest --ha`` from running the test models: some fail on purpose."""

collect_ignore_glob = ["*.ha"]
