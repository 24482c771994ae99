"""Error classes raised by gotpr.

Every error a user can trigger with bad input derives from :class:`GotprError`,
so a caller (the CLI, a Dagster asset) can report it as one clear line.
"""


class GotprError(Exception):
    """Base class for all gotpr errors that stem from input or configuration."""


class CityConfigError(GotprError):
    """A cities file is missing, malformed, or names an invalid field."""


class UnknownCityError(GotprError):
    """A city name is not in the configured cities."""


class ExtractError(GotprError):
    """A local OSM extract does not exist, is truncated, or is not OSM data."""


class OverpassError(GotprError):
    """The Overpass API could not be reached or answered with an error."""


class EmptyAreaError(GotprError):
    """An area yields no OSM features or no cell with enough nodes."""


class WarehouseError(GotprError):
    """A warehouse table is missing, or a query against it is refused."""


class NotBuiltError(WarehouseError):
    """A city's table or artifact has not been materialized yet."""


class TextInputError(GotprError):
    """A description is empty, too long, or otherwise unusable."""


class CheckpointError(GotprError):
    """A model checkpoint is missing, corrupt, or does not fit the model."""


class MissingExtraError(GotprError):
    """A feature needs an optional extra (``pip install 'gotpr[milvus]'``) that is not installed."""


class LockedError(WarehouseError):
    """Another live process holds the lock of a city or a partition."""


class BuildError(GotprError):
    """A Dagster build failed; the message names the step, its error and the log file."""


class BuildInterrupted(BuildError):
    """A build was stopped by SIGTERM or SIGINT; what was written before is kept."""


class LabelModelError(GotprError):
    """The packaged sentence model, or a label-vector cache, cannot be found or read."""
