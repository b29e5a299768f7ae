"""The error every unusable configuration raises: a file, a field or a parameter."""


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the file, field or parameter."""
