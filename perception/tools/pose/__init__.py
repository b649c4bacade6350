"""Tools (training, benchmarks, command lines) kept out of the runtime stage packages."""
