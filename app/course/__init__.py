"""What a lesson is, the registry, the runner, views as data, shared runs."""
