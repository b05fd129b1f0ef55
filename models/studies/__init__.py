"""Architecture studies (guide, "Parameter Optimization" to "Overall Architecture Comparison").

Each study is a pure function of a vehicle and an ``Event`` (``vehicle -> dict of metrics``)
returning pandas DataFrames; ``pipelines/study.py`` is the CLI that writes them.
"""

from models.studies import points_metric as _points_metric  # noqa: F401,I001  (registers the "points" event)
from models.studies.events import EVENTS, Event, event_from_config, make_event, register_event
from models.studies.parameters import Variable, get_param, variables_from_config, with_params
from models.studies.runner import ResultCache, evaluate, point_key

__all__ = ["EVENTS", "Event", "event_from_config", "make_event", "register_event", "Variable",
           "get_param", "variables_from_config", "with_params", "ResultCache", "evaluate",
           "point_key"]
