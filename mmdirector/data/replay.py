"""The replay buffer: episodes as .npz files in the run folder, plus their arrays in memory.

Two sources: demonstrations (read-only, loaded from a dataset folder, never evicted) and online
episodes (written to `directory` as episode_NNNNNN.npz when they end, reloaded from there when a
run resumes, the oldest evicted from memory beyond `capacity` steps; files are kept).

`sample` draws B sequences of T steps: a share `demo_share` of them from the demonstrations (when
both sources hold data), the rest from online episodes. A sequence starts at a step drawn
uniformly over all steps of its source; when its episode ends before T steps, it continues at the
start of another episode of the same source. Optionally a share `end_share` of the sequences is
placed to end exactly at an episode's last step (where the demos' success and the probes'
contacts are), oversampling those rare events. is_first is true at step 0 of every sequence and
wherever a new episode begins inside it, so the RSSM restarts there: no sequence crosses an
episode boundary without is_first. Images stay uint8 up to the model (`to_torch` keeps dtypes).
"""
from __future__ import annotations

import os
from collections import deque

import numpy as np
import torch

from mmdirector.data.episodes import EPISODE_KEYS, EpisodeError, list_episodes, load_dataset, load_episode, save_episode

# The keys of a sampled sequence: the episode format's keys, plus is_demo (B, T) marking demo rows
# and is_expert (B, T) marking the demo steps whose action is the expert's (the demos' optional
# `expert` key; false on online rows), the steps imitation learns from.
SEQUENCE_KEYS = tuple(EPISODE_KEYS)
DEMO_SEQUENCE_KEYS = SEQUENCE_KEYS + ("expert",)


class Replay:
    def __init__(self, directory: str | None, capacity: int, seq_len: int, demo_share: float = 0.0,
                 end_share: float = 0.0, fixed: list = ()):
        """directory: the run's episode folder (None: memory only); capacity: online steps kept in
        memory; seq_len: T; demo_share: fraction of each batch drawn from demonstrations;
        end_share: probability that a sequence ends at its episode's last step; fixed: episodes
        that join the online source without being written to the run folder (probe episodes as
        extra experience). They come before the online episodes and count against `capacity`
        like them; a resumed run passes them again, so its online source holds what an
        uninterrupted run's would, in the same order (the same draws follow the same seed)."""
        if not 0.0 <= demo_share <= 1.0:
            raise ValueError(f"demo_share must be in [0, 1], got {demo_share}")
        if not 0.0 <= end_share <= 1.0:
            raise ValueError(f"end_share must be in [0, 1], got {end_share}")
        if seq_len < 1 or capacity < 1:
            raise ValueError(f"seq_len and capacity must be positive, got {seq_len}, {capacity}")
        self.directory = directory
        self.capacity = int(capacity)
        self.seq_len = int(seq_len)
        self.demo_share = float(demo_share)
        self.end_share = float(end_share)
        self.demos: list[dict] = []
        self.online: deque[dict] = deque()
        self.online_steps = 0
        self._next_index = 0
        self._pending: dict = {}  # worker -> list of step dicts of the unfinished episode
        self._index_cache: dict = {}
        for episode in fixed:
            self._append_online(episode)
        if directory is not None:
            os.makedirs(directory, exist_ok=True)
            self._reload()

    # --------------------------------------------------------------------------- adding data
    def add_step(self, step: dict, worker: int = 0):
        """Append one step (the episode format's keys, one step each) of worker's episode; the
        episode is stored when step['is_last'] is true."""
        self._pending.setdefault(worker, []).append(step)
        if step["is_last"]:
            steps = self._pending.pop(worker)
            episode = {k: np.stack([np.asarray(s[k]) for s in steps]).astype(dtype)
                       for k, (dtype, _) in EPISODE_KEYS.items()}
            self.add_episode(episode)

    def add_episode(self, episode: dict, save: bool = True):
        """Add a finished online episode (dict of (L, ...) arrays); written to the run folder."""
        name = f"episode_{self._next_index:06d}.npz"
        self._next_index += 1
        if save and self.directory is not None:
            save_episode(os.path.join(self.directory, name), episode)
        self._append_online(episode)

    def load_demos(self, directory: str) -> int:
        """Load a demonstration dataset folder (validated); returns the number of episodes."""
        episodes = load_dataset(directory, demo=True)
        self.add_demos(episodes)
        return len(episodes)

    def add_demos(self, episodes: list):
        """Demonstrations (dicts of (L, ...) arrays); one without the optional `expert` key gets
        one (all true)."""
        self.demos.extend({**ep, "expert": ep.get("expert", np.ones(len(ep["reward"]), bool))} for ep in episodes)
        self._index_cache.pop("demo", None)

    def _append_online(self, episode):
        self.online.append(episode)
        self.online_steps += len(episode["reward"])
        while self.online_steps > self.capacity and len(self.online) > 1:
            self.online_steps -= len(self.online.popleft()["reward"])
        self._index_cache.pop("online", None)

    def _reload(self):
        """Resume: read the newest episode files of the run folder that fit in capacity."""
        try:
            files = list_episodes(self.directory)
        except EpisodeError:  # a new or empty folder
            return
        numbers = [os.path.basename(f)[len("episode_"):-len(".npz")] for f in files]
        self._next_index = 1 + max([int(n) for n in numbers if n.isdigit()], default=-1)
        chosen, steps = [], 0
        for f in reversed(files):
            ep = load_episode(f)
            chosen.append(ep)
            steps += len(ep["reward"])
            if steps >= self.capacity:
                break
        for ep in reversed(chosen):
            self._append_online(ep)

    # ------------------------------------------------------------------------------ sampling
    def __len__(self):
        return self.online_steps + sum(len(ep["reward"]) for ep in self.demos)

    def sample(self, batch_size: int, rng: np.random.Generator, demo_share: float | None = None) -> dict:
        """B sequences of T steps -> dict of numpy arrays (B, T, ...) with the episode format's keys
        (image / depth uint8) plus is_demo and is_expert (B, T) bool. demo_share overrides the
        replay's own for this batch (pre-training draws demonstrations only: 1.0)."""
        sources = self._sources(batch_size, self.demo_share if demo_share is None else demo_share)
        seqs = [self._sequence(src, rng) for src in sources]
        batch = {k: np.stack([s[k] for s in seqs]) for k in SEQUENCE_KEYS}
        batch["is_demo"] = np.repeat(np.array([s == "demo" for s in sources])[:, None], self.seq_len, 1)
        batch["is_expert"] = np.stack([s.get("expert", np.zeros(self.seq_len, bool)) for s in seqs])
        return batch

    def _sources(self, batch_size, demo_share):
        """Which source each of the B sequences comes from: round(demo_share * B) demo rows first."""
        if not self.demos and not self.online:
            raise ValueError("the replay is empty: add demos or online episodes before sampling")
        if not self.online:
            return ["demo"] * batch_size
        if not self.demos:
            return ["online"] * batch_size
        n_demo = int(round(demo_share * batch_size))
        return ["demo"] * n_demo + ["online"] * (batch_size - n_demo)

    def _episodes(self, source):
        return self.demos if source == "demo" else self.online

    def _cumulative(self, source):
        if source not in self._index_cache:
            lengths = np.array([len(ep["reward"]) for ep in self._episodes(source)])
            self._index_cache[source] = np.cumsum(lengths)
        return self._index_cache[source]

    def _sequence(self, source, rng):
        """One (T, ...) sequence from `source`, continuing into random episodes as needed."""
        episodes, cum = self._episodes(source), self._cumulative(source)
        keys = DEMO_SEQUENCE_KEYS if source == "demo" else SEQUENCE_KEYS
        parts, need = [], self.seq_len
        if self.end_share and rng.random() < self.end_share:
            e = int(rng.integers(len(episodes)))
            start = len(episodes[e]["reward"]) - need
            if start < 0:  # a short episode: its end sits at the end of the sequence
                parts.append(self._lead_in(episodes, -start, rng, keys))
                need, start = len(episodes[e]["reward"]), 0
        else:
            flat = int(rng.integers(cum[-1]))
            e = int(np.searchsorted(cum, flat, side="right"))
            start = flat - (int(cum[e - 1]) if e else 0)
        while need > 0:
            ep = episodes[e]
            stop = min(len(ep["reward"]), start + need)
            parts.append({k: ep[k][start:stop] for k in keys})
            need -= stop - start
            e, start = int(rng.integers(len(episodes))), 0
        seq = {k: np.concatenate([p[k] for p in parts]) for k in keys}
        seq["is_first"] = seq["is_first"].copy()
        seq["is_first"][0] = True  # the model starts every sequence from its initial state
        return seq

    def _lead_in(self, episodes, length, rng, keys=SEQUENCE_KEYS):
        """The last `length` steps of random episodes (several when they are short)."""
        parts = []
        while length > 0:
            ep = episodes[int(rng.integers(len(episodes)))]
            n = min(length, len(ep["reward"]))
            parts.insert(0, {k: ep[k][len(ep["reward"]) - n:] for k in keys})
            length -= n
        return {k: np.concatenate([p[k] for p in parts]) for k in keys}


def episodes_to_batch(episodes: list) -> dict:
    """Whole episodes -> one batch (b, Lmax, ...), shorter episodes padded by repeating their last
    step (padding comes after an episode's end, so it never changes the states before)."""
    lmax = max(len(ep["reward"]) for ep in episodes)
    batch = {}
    for k in SEQUENCE_KEYS:
        rows = []
        for ep in episodes:
            v = np.asarray(ep[k])
            pad = lmax - len(v)
            rows.append(np.concatenate([v, np.repeat(v[-1:], pad, 0)]) if pad else v)
        batch[k] = np.stack(rows)
    batch["is_first"][:, 1:] = False
    batch["is_first"][:, 0] = True
    return batch


def to_torch(batch: dict, device="cpu") -> dict:
    """numpy batch -> torch tensors on device, dtypes kept (uint8 images stay uint8)."""
    dev = torch.device(device)
    pin = dev.type == "cuda"
    out = {}
    for k, v in batch.items():
        t = torch.from_numpy(np.ascontiguousarray(v))
        out[k] = t.pin_memory().to(dev, non_blocking=True) if pin else t.to(dev)
    return out
