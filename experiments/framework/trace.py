"""Traces: named, unit-carrying time series that experiments produce and analyses consume.

On disk a trace is one ``.npz`` file (``numpy.load`` reads it without the testbed):

``time_s``
    sample times (s), shape ``(n,)``
``<channel>``
    one float array of shape ``(n,)`` per channel
``__names__``, ``__units__``, ``__descriptions__``
    string arrays, one entry per channel in file order, giving the unit (SI, e.g. ``"rad"``,
    ``"N m"``) and a one-line description of each channel.

:meth:`Trace.to_csv` writes the same samples as CSV (``testbed export RUN_FOLDER``) and
:meth:`Trace.to_dataframe` gives a pandas DataFrame (the ``[pandas]`` extra).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Trace"]

_META = ("__names__", "__units__", "__descriptions__")


@dataclass
class Trace:
    """Time series on a common time base.

    Parameters
    ----------
    time_s : numpy.ndarray
        Sample times (s).
    channels : dict of str to numpy.ndarray
        Channel arrays, each the length of ``time_s``.
    units : dict of str to str
        Unit of each channel.
    descriptions : dict of str to str
        One-line description of each channel.
    """

    time_s: np.ndarray
    channels: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    descriptions: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        self.time_s = np.asarray(self.time_s, dtype=float)
        for name, values in self.channels.items():
            self.channels[name] = np.asarray(values, dtype=float)
            if self.channels[name].shape != self.time_s.shape:
                raise ValueError(f"channel {name!r} has shape {self.channels[name].shape}, "
                                 f"time has {self.time_s.shape}")
            if name not in self.units:
                raise ValueError(f"channel {name!r} has no unit")

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time_s":
            return self.time_s
        try:
            return self.channels[name]
        except KeyError:
            raise KeyError(f"no channel {name!r}; channels: {sorted(self.channels)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.channels

    def __len__(self) -> int:
        return self.time_s.size

    @property
    def names(self) -> list[str]:
        return list(self.channels)

    def add(self, name: str, values, unit: str, description: str = "") -> None:
        values = np.asarray(values, dtype=float)
        if values.shape != self.time_s.shape:
            raise ValueError(f"channel {name!r} has shape {values.shape}, time has "
                             f"{self.time_s.shape}")
        self.channels[name] = values
        self.units[name] = unit
        self.descriptions[name] = description

    def window(self, start_s: float, stop_s: float) -> Trace:
        """The samples with ``start_s <= t < stop_s``."""
        keep = (self.time_s >= start_s) & (self.time_s < stop_s)
        return Trace(self.time_s[keep], {k: v[keep] for k, v in self.channels.items()},
                     dict(self.units), dict(self.descriptions))

    def column_names(self) -> list[str]:
        """``time_s`` and each channel as ``name[unit]``: the CSV header and DataFrame columns."""
        return ["time_s", *(f"{n}[{self.units[n]}]" for n in self.names)]

    def to_csv(self, path: str | Path) -> Path:
        """Write the trace as CSV: a header row of :meth:`column_names`, one row per sample.

        Numbers are written with 17 significant digits (``%.17g``), which reads back to the
        same float64; non-finite values as ``nan``/``inf``.
        """
        path = Path(path)
        data = np.column_stack([self.time_s, *self.channels.values()])
        np.savetxt(path, data.reshape(len(self), -1), delimiter=",", fmt="%.17g",
                   header=",".join(self.column_names()), comments="")
        return path

    def to_dataframe(self):
        """The trace as a :class:`pandas.DataFrame`: a ``time_s`` index, one column per channel
        named ``name[unit]``, the descriptions in ``DataFrame.attrs["descriptions"]``.

        Needs the ``pandas`` extra (``pip install 'haptic-testbed[pandas]'``).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Trace.to_dataframe needs pandas: pip install "
                              "'haptic-testbed[pandas]'") from None
        names = self.column_names()[1:]
        frame = pd.DataFrame(dict(zip(names, self.channels.values(), strict=True)),
                             index=pd.Index(self.time_s, name="time_s"))
        frame.attrs["units"] = dict(self.units)
        frame.attrs["descriptions"] = dict(self.descriptions)
        return frame

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        names = self.names
        np.savez_compressed(
            path, time_s=self.time_s, **self.channels,
            __names__=np.array(names, dtype=str),
            __units__=np.array([self.units[n] for n in names], dtype=str),
            __descriptions__=np.array([self.descriptions.get(n, "") for n in names], dtype=str),
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trace:
        with np.load(Path(path), allow_pickle=False) as f:
            names = [str(n) for n in f["__names__"]]
            return cls(
                f["time_s"], {n: f[n] for n in names},
                dict(zip(names, (str(u) for u in f["__units__"]), strict=True)),
                dict(zip(names, (str(d) for d in f["__descriptions__"]), strict=True)),
            )
