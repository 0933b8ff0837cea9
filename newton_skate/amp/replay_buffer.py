"""Circular replay buffer of policy AMP windows, the "fake" side of the discriminator batch.

AMP trains D on policy windows drawn from the last few rollouts, not only the latest one, so that D does not
overfit to the current policy (Peng et al. 2021; the roller-skating paper is silent on the buffer, we keep the
common choice). rsl-rl collects rollouts under ``torch.inference_mode()``; tensors created there are inference
tensors and can never enter autograd. The storage is therefore allocated once, at construction (outside inference
mode), and rollouts only write into it in place, which yields normal tensors that D's update can differentiate.

Inserts take an optional per-row ``keep`` mask (AMPPPO drops windows with non-finite values). The write position and
the fill level are device tensors, so a masked insert costs no host sync: kept rows go to consecutive slots, dropped
rows to one scratch row behind the ring that is never read.
"""

from __future__ import annotations

import torch


class AMPReplayBuffer:
    """Fixed-capacity FIFO of AMP windows ``[capacity, dim]`` with uniform sampling."""

    def __init__(self, capacity: int, dim: int, *, device: str | torch.device = "cpu") -> None:
        """Allocate the storage.

        Args:
            capacity: Number of windows kept; older windows are overwritten first.
            dim: Size of one flattened AMP window.
            device: Torch device of the storage.

        Raises:
            RuntimeError: If called under ``torch.inference_mode()`` (the storage would be unusable for training).
        """
        if capacity <= 0:
            raise ValueError(f"Replay buffer capacity must be positive, got {capacity}.")
        if torch.is_inference_mode_enabled():
            raise RuntimeError(
                "AMPReplayBuffer must be allocated outside torch.inference_mode(): its samples feed the discriminator's"
                " autograd graph, and inference tensors cannot be saved for backward."
            )
        self.capacity = capacity
        self.dim = dim
        self.device = torch.device(device)
        self._rows = torch.zeros(capacity + 1, dim, device=self.device)
        """The ring ``[:capacity]`` plus one scratch row that absorbs dropped windows."""
        self.storage = self._rows[:capacity]
        """The ring of stored windows ``[capacity, dim]`` (a view)."""
        self._next = torch.zeros((), dtype=torch.long, device=self.device)
        """Slot of the next kept window."""
        self._size = torch.zeros((), dtype=torch.long, device=self.device)
        """Number of stored windows, at most ``capacity``."""

    def __len__(self) -> int:
        """Return the number of windows stored (reads the device counter: one host sync)."""
        return int(self._size)

    def insert(self, windows: torch.Tensor, keep: torch.Tensor | None = None) -> None:
        """Append the rows of ``windows [n, dim]`` where ``keep [n]`` is true (all when None), in order, overwriting
        the oldest ones once full. Valid inside inference mode; no host sync."""
        if windows.ndim != 2 or windows.shape[1] != self.dim:
            raise ValueError(f"Expected AMP windows of shape [n, {self.dim}], got {tuple(windows.shape)}.")
        n = windows.shape[0]
        if keep is None:
            keep = torch.ones(n, dtype=torch.bool, device=self.device)
        elif keep.shape != (n,):
            raise ValueError(f"keep mask must have shape ({n},) like the windows' rows, got {tuple(keep.shape)}.")
        keep = keep.to(self.device, torch.bool)
        rank = torch.cumsum(keep.long(), 0)  # 1-based rank of each kept row
        num_kept = rank[-1] if n > 0 else torch.zeros((), dtype=torch.long, device=self.device)
        # only the newest `capacity` kept rows can survive this insert (older ones would share slots with them)
        survives = keep & (rank > num_kept - self.capacity)
        slot = torch.where(survives, (self._next + rank - 1) % self.capacity, self.capacity)
        self._rows.index_copy_(0, slot, windows.to(self.device, self._rows.dtype))
        self._next.copy_((self._next + num_kept) % self.capacity)
        self._size.copy_(torch.clamp(self._size + num_kept, max=self.capacity))

    def sample(self, n: int) -> torch.Tensor:
        """Draw ``n`` stored windows uniformly with replacement; returns a fresh ``[n, dim]`` tensor."""
        if len(self) == 0:
            raise RuntimeError("Cannot sample from an empty AMP replay buffer; insert policy windows first.")
        index = (torch.rand(n, device=self.device) * self._size).long().clamp_(max=self.capacity - 1)
        return self.storage[index]

    def latest(self, n: int) -> torch.Tensor:
        """Return the ``min(n, len(self))`` most recently inserted windows, oldest first."""
        n = min(n, len(self))
        index = (self._next - n + torch.arange(n, device=self.device)) % self.capacity
        return self.storage[index]
