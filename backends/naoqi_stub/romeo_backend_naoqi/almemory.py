"""ALMemory: a key-value store with events, and the joint sensor and actuator keys updated every cycle."""

from __future__ import annotations

import threading
from typing import Any

import qi

from romeo_sdk.errors import CommandError

from .naoqi_api import actuator_key, sensor_key


class _Subscriber:
    """What ``ALMemory.subscriber(key)`` returns: ``.signal`` fires with each new value of the key."""

    def __init__(self) -> None:
        self.signal = qi.Signal("(m)")


@qi.multiThreaded()
class ALMemory:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._data: dict[str, Any] = {}
        self._subscribers: dict[str, list[_Subscriber]] = {}

    def getData(self, key) -> Any:
        with self._lock:
            if key not in self._data:
                raise CommandError(f"ALMemory.getData: no data under key '{key}' (getDataList lists the keys)")
            return self._data[key]

    def getListData(self, keys) -> list:
        return [self.getData(k) for k in keys]

    def insertData(self, key, value) -> None:
        if not isinstance(key, str):
            raise CommandError(f"ALMemory.insertData: a key is a string, got {key!r}")
        with self._lock:
            self._data[key] = value
            subs = list(self._subscribers.get(key, ()))
        for s in subs:
            s.signal(value)

    def raiseEvent(self, name, value) -> None:
        self.insertData(name, value)

    def getDataList(self, filter) -> list:
        with self._lock:
            return sorted(k for k in self._data if str(filter) in k)

    def getDataListName(self) -> list:
        with self._lock:
            return sorted(self._data)

    def subscriber(self, event) -> _Subscriber:
        if not isinstance(event, str):
            raise CommandError(f"ALMemory.subscriber: an event name is a string, got {event!r}")
        s = _Subscriber()
        with self._lock:
            subs = self._subscribers.setdefault(event, [])
            subs.append(s)
            del subs[:-64]  # the newest 64 per key: a client that never lets go cannot grow this
        return s

    @qi.nobind
    def update_joints(self, sensors: dict[str, float], actuators: dict[str, float]) -> None:
        """The motion cycle's values (server side only, never a client's to call)."""
        with self._lock:
            for n, v in sensors.items():
                self._data[sensor_key(n)] = float(v)
            for n, v in actuators.items():
                self._data[actuator_key(n)] = float(v)
