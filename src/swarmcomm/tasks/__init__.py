"""Tasks: one file per task behind :class:`Task`, one registry (:func:`get_task`, :func:`names`)."""

from swarmcomm.tasks.base import Task, TaskState, get_task, names, register

__all__ = ["Task", "TaskState", "get_task", "names", "register"]
