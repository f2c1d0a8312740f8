"""Reference joint positions from a LeRobot-format dataset, for the reference_motion term.

A LeRobot dataset is a directory with ``meta/info.json`` (``codebase_version``, ``fps``,
``features``, ``data_path``, ``chunks_size``) and parquet files of frames:

* **v2.x** — one file per episode at ``data_path`` formatted with ``episode_chunk``
  (episode // chunks_size) and ``episode_index``, e.g.
  ``data/chunk-000/episode_000000.parquet``;
* **v3.0** — many episodes per file; ``meta/episodes/chunk-*/file-*.parquet`` tells each
  episode's ``data/chunk_index`` and ``data/file_index``, and ``data_path`` is formatted
  with ``chunk_index`` and ``file_index``; rows are picked by ``episode_index``.

The positions are the values of one feature (``observation.state`` by default), one list
per frame. When ``features[feature].names`` lists joint names (a list, or a mapping with
one list such as ``{"motors": [...]}``) the policy's joints are picked by name; otherwise
the feature must have exactly one column per policy joint, in the policy's order. Time is
the ``timestamp`` column (from the episode's first frame) or ``frame_index / fps``;
:meth:`LeRobotReferenceMotion.sample` interpolates linearly and holds the last frame at the
end, or loops.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.policy.errors import PolicyError


class LeRobotReferenceMotion:
    """One episode of a LeRobot dataset, as joint positions over time (policy joint order)."""

    def __init__(
        self,
        root: str | Path,
        joint_names: Sequence[str],
        episode: int = 0,
        feature: str = "observation.state",
        loop: bool = False,
    ) -> None:
        self.root = Path(root)
        self.loop = loop
        info = self._info()
        self.version = str(info.get("codebase_version", ""))
        features = info.get("features")
        if not isinstance(features, dict) or feature not in features:
            known = sorted(features) if isinstance(features, dict) else []
            raise PolicyError(f"{self.root}: feature {feature!r} is not in meta/info.json "
                              f"(features: {known})")
        table = self._episode_table(info, episode)
        if feature not in table.column_names:
            raise PolicyError(f"{self.root}: episode {episode} has no column {feature!r}")
        values = np.asarray(table.column(feature).to_pylist(), dtype=float)
        if values.ndim != 2 or len(values) == 0:
            raise PolicyError(f"{self.root}: {feature} of episode {episode} is not a list of "
                              "vectors, one per frame")
        columns = _columns(features[feature].get("names"), joint_names, values.shape[1],
                           feature, self.root)
        self.positions = np.ascontiguousarray(values[:, columns])
        if not np.isfinite(self.positions).all():
            raise PolicyError(f"{self.root}: {feature} of episode {episode} holds non-finite "
                              "values")
        self.times = self._times(table, info, len(values))
        self.duration = float(self.times[-1])
        if len(self.times) > 1:
            self.velocities = np.gradient(self.positions, self.times, axis=0)
        else:
            self.velocities = np.zeros_like(self.positions)

    def _info(self) -> dict[str, Any]:
        path = self.root / "meta" / "info.json"
        try:
            info = json.loads(path.read_text())
        except FileNotFoundError:
            raise PolicyError(f"{self.root} is not a LeRobot dataset: {path} is missing") from None
        except (OSError, json.JSONDecodeError) as exc:
            raise PolicyError(f"{path} cannot be read: {exc}") from None
        if not isinstance(info, dict):
            raise PolicyError(f"{path} is not a JSON object")
        return info

    def _episode_table(self, info: dict[str, Any], episode: int) -> Any:
        import pyarrow.compute as pc
        import pyarrow.parquet as pq

        template = info.get("data_path")
        if not isinstance(template, str):
            raise PolicyError(f"{self.root}: meta/info.json has no data_path")
        version = self.version
        try:
            if version.startswith("v2"):
                chunk = episode // int(info.get("chunks_size", 1000))
                path = self.root / template.format(episode_chunk=chunk, episode_index=episode)
                table = pq.read_table(path)
            elif version.startswith("v3"):
                chunk_index, file_index = self._v3_location(episode)
                path = self.root / template.format(chunk_index=chunk_index,
                                                   file_index=file_index)
                table = pq.read_table(path)
                table = table.filter(pc.equal(table.column("episode_index"), episode))
            else:
                raise PolicyError(f"{self.root}: codebase_version {version!r} is not a LeRobot "
                                  "format bar reads (v2.x, v3.0)")
        except (FileNotFoundError, OSError) as exc:
            raise PolicyError(f"{self.root}: episode {episode} cannot be read: {exc}") from None
        except KeyError as exc:
            raise PolicyError(f"{self.root}: data_path {template!r} uses {exc}, which this "
                              f"{version} reader does not know") from None
        if table.num_rows == 0:
            raise PolicyError(f"{self.root}: episode {episode} has no frames")
        return table

    def _v3_location(self, episode: int) -> tuple[int, int]:
        import pyarrow.parquet as pq

        files = sorted((self.root / "meta" / "episodes").rglob("*.parquet"))
        if not files:
            raise PolicyError(f"{self.root}: v3.0 dataset without meta/episodes/*.parquet")
        for path in files:
            rows = pq.read_table(path).to_pylist()
            for row in rows:
                if int(row.get("episode_index", -1)) == episode:
                    return int(row["data/chunk_index"]), int(row["data/file_index"])
        raise PolicyError(f"{self.root}: episode {episode} is not in meta/episodes")

    @staticmethod
    def _times(table: Any, info: dict[str, Any], frames: int) -> NDArray[np.float64]:
        if "timestamp" in table.column_names:
            t = np.asarray(table.column("timestamp").to_pylist(), dtype=float)
            t = t - t[0]
        else:
            fps = float(info.get("fps", 0) or 0)
            if fps <= 0:
                raise PolicyError("dataset has neither timestamps nor a positive fps")
            t = np.arange(frames) / fps
        if np.any(np.diff(t) <= 0):
            raise PolicyError("dataset timestamps are not increasing")
        return t

    def sample(self, time: float, position: NDArray[Any],
               velocity: NDArray[Any] | None = None) -> None:
        """Write the reference at ``time`` (s since the episode started) into the outputs."""
        t = time
        if self.loop and self.duration > 0:
            t = time % self.duration
        times = self.times
        if t <= 0.0 or len(times) == 1:
            i, w = 0, 0.0
        elif t >= self.duration:
            i, w = len(times) - 2, 1.0
        else:
            i = int(np.searchsorted(times, t, side="right")) - 1
            w = (t - times[i]) / (times[i + 1] - times[i])
        if len(times) == 1:
            position[:] = self.positions[0]
            if velocity is not None:
                velocity[:] = 0.0
            return
        p = self.positions
        position[:] = p[i] + w * (p[i + 1] - p[i])
        if velocity is not None:
            v = self.velocities
            velocity[:] = v[i] + w * (v[i + 1] - v[i])


def _columns(names: Any, joints: Sequence[str], width: int, feature: str,
             root: Path) -> list[int]:
    if isinstance(names, dict) and len(names) == 1:
        names = next(iter(names.values()))
    if isinstance(names, list) and all(isinstance(n, str) for n in names):
        missing = [j for j in joints if j not in names]
        if missing:
            raise PolicyError(f"{root}: {feature} names {names}; the policy's joints "
                              f"{missing} are not among them")
        return [names.index(j) for j in joints]
    if width != len(joints):
        raise PolicyError(f"{root}: {feature} has {width} values per frame and no joint "
                          f"names; the policy has {len(joints)} joints")
    return list(range(width))
