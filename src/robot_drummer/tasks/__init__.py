"""mjlab tasks of the project (``tasks/drumming``), laid out as mjlab lays out its own."""

# mjlab's __init__ loads our task entry point (tasks.drumming.config.g1): importing
# mjlab before any task module means none of ours is half-initialized when it does.
import mjlab  # noqa: F401
