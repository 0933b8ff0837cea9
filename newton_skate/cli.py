"""Shared command-line plumbing of every entry point (``train.py``, ``evaluate.py``, ``python -m newton_skate.*``).

- **One-line errors.** ``run_main`` turns a user's mistake into ``error: <problem and what to do>`` on stderr and
  a non-zero exit (2 for a bad argument, 1 otherwise), never a traceback; an unexpected exception is also one
  line, naming its type and pointing at ``--verbose``, which shows the full traceback.
- **Fail fast.** The ``check_*`` / ``resolve_*`` functions validate devices, sizes and paths *before* any
  environment is built (building one costs 10-20 s on a CPU), so a mistake is answered in about the time it takes
  to import torch. The checks that need to know the package's data stand on their own floors and raise
  ``CliError`` from there: wheel models (``robot/asset_check.py``), checkpoints and relay folders
  (``checkpoints/files.py``), train.py's arguments and motion files (``training/train.py``).
- **Quiet by default.** Warp's banner, kernel-load lines and missing-driver warning, the ONNX exporter's
  torchvision notes and known library deprecation warnings are hidden; ``--verbose`` brings them back.
- **Bottom floor.** This module imports nothing of the package (docs/architecture.md), so every entry point and
  every layer can use it.
- **Interrupts.** Ctrl-C and SIGTERM raise ``KeyboardInterrupt`` so entry points can close their outputs
  (checkpoint + TensorBoard writer, .rrd recordings, a partial report); the process then exits 130.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import logging
import os
import re
import shutil
import signal
import sys
import tempfile
import time
import typing
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

PROCESS_START = time.time()
"""Roughly when this process started (every entry point imports this module first): a relay chunk's wall clock
where ``/proc`` cannot tell (``relay/handover.py``)."""

VERBOSE_FLAG = "--verbose"
VERBOSE_HELP = "Add --verbose to show library logs and full tracebacks."
"""Appended to every command's help text (the flag is handled here, before the command's own parser)."""

CUDA_DRIVER_WARNING = "Could not find or load the NVIDIA CUDA driver"
"""Warp prints this from C on every CPU-only start (the CPU device works regardless)."""

_USER_ERRORS = (ValueError, FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError)
"""Exceptions whose message already names the problem (our validation raises these)."""


class CliError(ValueError):
    """A mistake in the command line or its inputs; the message says what is wrong and what to do."""

    def __init__(self, message: str, *, exit_code: int = 2):
        super().__init__(message)
        self.exit_code = exit_code


class MissingInputError(CliError, FileNotFoundError):
    """A file or folder named on the command line does not exist."""


# --------------------------------------------------------------------------- running an entry point


def split_verbose(argv: Sequence[str]) -> tuple[list[str], bool]:
    """Remove ``--verbose`` from ``argv``; return (the rest, whether it was given)."""
    rest = [a for a in argv if a != VERBOSE_FLAG]
    return rest, len(rest) != len(argv)


def run_main(entry: Callable[[list[str]], object], argv: Sequence[str] | None = None) -> None:
    """Run ``entry(argv)`` (it parses the arguments and does the work) with quiet output and one-line errors.

    Exits the process: 0 on success, 2 for a ``CliError`` (a bad argument), 1 for any other error, 130 when
    interrupted. ``--verbose`` anywhere in ``argv`` restores library output and lets exceptions propagate.
    """
    args, verbose = split_verbose(sys.argv[1:] if argv is None else argv)
    configure_output(verbose=verbose)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    if not verbose:
        # an interrupt that lands in a finalizer (a progress bar's __del__, a generator being closed) is reported
        # by Python as a 10-line "Exception ignored in ..." block before our one "interrupted" line
        sys.unraisablehook = _drop_keyboard_interrupts(sys.unraisablehook)
    try:
        with one_line_parse_errors():
            entry(args)
    except KeyboardInterrupt:
        _close_recordings()
        print("interrupted", file=sys.stderr)
        raise SystemExit(130) from None
    except Exception as error:
        _close_recordings()
        if verbose:
            raise
        print(f"error: {error_line(error)}", file=sys.stderr)
        raise SystemExit(error.exit_code if isinstance(error, CliError) else 1) from None


def _drop_keyboard_interrupts(hook: Callable) -> Callable:
    """Wrap ``sys.unraisablehook`` so that a ``KeyboardInterrupt`` raised where Python cannot propagate it is
    dropped (the interrupt itself is reported once, as ``interrupted``); anything else still reaches ``hook``."""

    if getattr(hook, "drops_keyboard_interrupts", False):
        return hook  # an earlier command of this process wrapped it (tests run many in one interpreter)

    def unraisable(report) -> None:
        if not isinstance(report.exc_value, KeyboardInterrupt):
            hook(report)

    unraisable.drops_keyboard_interrupts = True
    return unraisable


def _close_recordings() -> None:
    """End the .rrd files a failed or interrupted command still had open (only if the recorder was imported)."""
    recorder = sys.modules.get("newton_skate.replay.recorder")
    if recorder is not None:
        for path in recorder.close_open_recorders():
            say(f"closed the recording {path} (frames up to the interruption)")


def error_line(error: BaseException) -> str:
    """One line naming the problem: the message of a user error, type + message + a hint for anything else."""
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        message = f"{error.filename}: {error.strerror.lower()}"
    else:
        message = str(error) or type(error).__name__
    message = pxr_error_summary(message)
    message = " ".join(line.strip() for line in message.strip().splitlines() if line.strip())
    if type(error).__name__ == "ErrorException" and type(error).__module__.startswith("pxr"):
        return message  # a USD parse/open error: the summary names the file, line and column
    if isinstance(error, (CliError, *_USER_ERRORS)):
        return message
    return f"{type(error).__name__}: {message} (unexpected; rerun with --verbose for the traceback)"


_PXR_ERROR = re.compile(r"Error in '[^']*' at line \d+ in file \S+ : '(.*?)'(?=\s*Error in '|\s*\)?\s*\Z)",
                        re.S)
"""One error of a pxr ``Tf.ErrorException`` text: ``Error in '<C++ function>' at line N in file F : '<message>'``."""


def pxr_error_summary(text: str) -> str:
    """``text`` with the errors of a pxr error text cut to their messages, C++ locations dropped (``bad.usda:2:3:
    Expected ) at 'bad' in </>; Failed to open layer @bad.usda@``); text without one is returned unchanged."""
    found = list(_PXR_ERROR.finditer(text))
    if not found:
        return text
    messages = "; ".join(m.group(1).strip() for m in found if m.group(1).strip())
    before = text[: found[0].start()].strip()
    return before + (" " if before and not before.endswith("(") else "") + messages + text[found[-1].end():]


def first_line(error: BaseException, limit: int = 100) -> str:
    """The first line of ``error``'s message, cut to ``limit`` characters."""
    text = (str(error).strip().splitlines() or [""])[0]
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _raise_keyboard_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


# --------------------------------------------------------------------------- quiet output


_verbose = False
"""Whether the running command was given --verbose (``configure_output`` sets it)."""


def configure_output(*, verbose: bool) -> None:
    """Silence (or, with ``verbose``, keep) the start-up and library noise of Warp, torch and rsl-rl."""
    import warp as wp

    global _verbose
    _verbose = verbose
    if verbose:
        wp.init()
        return
    wp.config.log_level = wp.LOG_WARNING  # banner and "Module ... load on device" lines are INFO
    _init_warp_without_driver_warning()
    # torch.onnx registers torchvision ops when exporting and logs a warning per op when torchvision is absent
    logging.getLogger("torch.onnx._internal.exporter._registration").setLevel(logging.ERROR)
    # torch 2.13's own exporter trips its pytree deprecation while copying the graph (not our code)
    warnings.filterwarnings("ignore", message=r".*LeafSpec.*", category=FutureWarning)


def _init_warp_without_driver_warning() -> None:
    """``wp.init()`` with stderr captured at the file-descriptor level (Warp warns from C), re-printing all but
    the missing-CUDA-driver line."""
    import warp as wp

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        text = captured.read().decode(errors="replace")
    for line in text.splitlines():
        if CUDA_DRIVER_WARNING not in line:
            print(line, file=sys.stderr)


@contextlib.contextmanager
def library_output_hidden():
    """Hide what a library prints to stdout inside the block (rsl-rl's 30-line model summary when a runner is
    built), unless the command was given --verbose."""
    if _verbose:
        yield
        return
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def say(message: str) -> None:
    """Print one ``[newton-skate]`` status line."""
    print(f"[newton-skate] {message}", flush=True)


def default_hint(text: object, metavar: str) -> object:
    """tyro field marker for an option whose ``None`` default is resolved at run time: help says ``(default:
    text)`` instead of "(default: None)" and shows ``metavar`` instead of ``{None}|INT`` (None is not for typing)."""
    import tyro

    return tyro.conf.arg(help_behavior_hint=f"(default: {text})", metavar=metavar)


# --------------------------------------------------------------------------- one-line parse errors

_VALUE_KINDS = {"INT": "an integer", "FLOAT": "a number", "PATH": "a path", "STR": "a string"}


@contextlib.contextmanager
def one_line_parse_errors(flags: Sequence[str] = ()):
    """While active, tyro's boxed parse errors (a wrong choice, a mistyped flag, a non-integer) become a
    ``CliError`` of one line, through tyro's parse-error hook (``tyro._errors.on_parse_error``, tyro 1.0.17);
    ``flags`` (the command's, ``dataclass_flags``) give a mistyped flag a "did you mean". Off with --verbose.

    tyro marks the hook as experimental: a tyro without it keeps its own boxes (tests/cli/test_mistakes.py fails).
    """
    try:
        from tyro import _errors
    except ImportError:
        _errors = None
    if _errors is None or _verbose:
        yield
        return
    with _errors.on_parse_error(functools.partial(_raise_parse_error, flags=tuple(flags))):
        yield


def dataclass_flags(cls) -> list[str]:
    """The ``--flags`` of dataclass ``cls``'s fields, nested dataclasses flattened (tyro's ``OmitArgPrefixes``)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    flags = []
    for f in dataclasses.fields(cls):
        if f.default_factory is not dataclasses.MISSING and dataclasses.is_dataclass(f.default_factory):
            flags += dataclass_flags(f.default_factory)
        else:
            # a field renamed with tyro.conf.arg(name=...) is that flag (``overrides`` is ``--set``)
            renamed = [m.name for m in getattr(hints.get(f.name), "__metadata__", ()) if getattr(m, "name", None)]
            flag = (renamed[0] if renamed else f.name).replace("_", "-")
            flags.append("--" + flag)
            if isinstance(f.default, bool):  # tyro's flag pair
                flags.append("--no-" + flag)
    return flags


def _raise_parse_error(event, *, flags: tuple[str, ...] = ()) -> None:
    """tyro hook: raise the ``CliError`` that says what was wrong with the command line in one line."""
    try:
        message = parse_error_message(event, flags=flags)
    except Exception:  # the event's fields are tyro internals: if they changed, still one line
        message = None
    prog = getattr(event, "prog", "the command")
    raise CliError(message or f"the command line could not be parsed ({type(event).__name__}); see `{prog} --help`")


def parse_error_message(event, *, flags: Sequence[str] = ()) -> str | None:
    """The one-line text of a tyro ``ParseErrorEvent`` (None for a kind this function does not know)."""
    import difflib

    from tyro import _errors

    help_hint = f"`{event.prog} --help` lists the options"
    if isinstance(event, _errors.InvalidChoice):
        choices = sorted(c for c in event.choices if c != "None")
        return f"{event.argument.display_name()} {event.value!r}: not one of {', '.join(choices)}"
    if isinstance(event, _errors.UnrecognizedArgs):
        given = [t.split("=", 1)[0] for t in event.tokens if t.startswith("-")]  # `--num-env 3`: not the 3
        what = "option" if given else "argument"
        words = given or event.tokens
        close = [m for word in given for m in difflib.get_close_matches(word, flags, n=1, cutoff=0.6)]
        guess = f" (did you mean {' '.join(close)}?)" if close else ""
        files = [t for t in event.tokens if not t.startswith("-") and Path(t).suffix]
        path_flags = [f for f in flags if f.endswith("path")]
        if not given and files and path_flags:  # `usd inspect missing.usda`: a file is passed with its flag
            guess = f" (pass a file with {path_flags[0]}: {path_flags[0]} {files[0]})"
        if not given and "--set" in flags and all("=" in t for t in event.tokens):  # `--set a=1 b=2`
            guess = f" (each KEY=VALUE needs its own --set: --set {' --set '.join(event.tokens)})"
        return f"unrecognized {what}{'s' if len(words) > 1 else ''} {' '.join(words)}{guess}; {help_hint}"
    if isinstance(event, _errors.MissingArgs):
        names = [a.arg.display_name() for a in event.missing_arguments]
        return f"missing {', '.join(names)} (required); {help_hint}"
    if isinstance(event, _errors.BadValue):
        return f"{event.argument.display_name()} needs a value; {help_hint}"
    if isinstance(event, _errors.InstantiationFailure) and event.argument is not None:
        flag = event.argument.display_name()
        metavar = str(event.argument.lowered.metavar or "").replace("{None}|", "")
        # "no type matching {None}|INT could be instantiated from ['four']" / "... to float: 'x'"
        found = re.search(r"instantiated from \[(.*?)\]", event.message) or re.search(r"'([^']*)'\s*$",
                                                                                     event.message.splitlines()[0])
        if found and metavar in _VALUE_KINDS:
            return f"{flag} {found.group(1).strip(chr(39))!r}: expected {_VALUE_KINDS[metavar]}"
        return f"{flag}: {' '.join(event.message.split())}"
    return None


# --------------------------------------------------------------------------- validation before building


def check_positive(flag: str, value: float | None, *, integer: bool = True) -> None:
    """Raise ``CliError`` unless ``value`` is None or > 0."""
    if value is not None and not value > 0:
        raise CliError(f"{flag} must be {'a positive integer' if integer else '> 0'}, got {value}")


def resolve_device(device: str | None, *, flag: str = "--device") -> str:
    """Return the device to use (``cpu`` or ``cuda:N``; None: CUDA when available); raise ``CliError`` for one
    this machine does not have."""
    import warp as wp

    if device is None:
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    text = device.strip().lower()
    if text == "cpu":
        return "cpu"
    match = re.fullmatch(r"cuda(?::(\d+))?", text)
    if match is None:
        raise CliError(f"{flag} {device!r}: expected cpu, cuda or cuda:N")
    count = wp.get_cuda_device_count()
    if count == 0:
        raise CliError(f"{flag} {device}: this machine has no usable CUDA device (Warp finds no NVIDIA driver); "
                       f"use --device cpu or leave {flag} out")
    index = int(match.group(1) or 0)
    if index >= count:
        raise CliError(f"{flag} {device}: this machine has {count} CUDA device(s), cuda:0 to cuda:{count - 1}")
    import torch

    if not torch.cuda.is_available():
        raise CliError(f"{flag} {device}: Warp sees a GPU but this torch is a CPU build; install a CUDA build of "
                       "torch (README, Set-up) or use --device cpu")
    return f"cuda:{index}"


def check_input_file(path: Path | None, *, flag: str, suffixes: tuple[str, ...] = ()) -> None:
    """Raise ``CliError`` unless ``path`` is None or an existing file (with one of ``suffixes``)."""
    if path is None:
        return
    if not Path(path).is_file():
        raise MissingInputError(f"{flag} {path} does not exist" if not Path(path).exists() else
                                f"{flag} {path} is a folder, not a file")
    if suffixes and Path(path).suffix.lower() not in suffixes:
        raise CliError(f"{flag} {path}: expected a {' or '.join(suffixes)} file")


def check_output_file(path: Path | None, *, flag: str, suffixes: tuple[str, ...] = ()) -> Path | None:
    """Check an output path's extension and that its folder can be created; return it absolute (or None)."""
    if path is None:
        return None
    path = Path(path).expanduser()
    if suffixes and path.suffix.lower() not in suffixes:
        raise CliError(f"{flag} {path}: expected a path ending in {' or '.join(suffixes)}")
    if path.is_dir():
        raise CliError(f"{flag} {path} is a folder; give a file name")
    parent = path.resolve().parent
    existing = next((p for p in (parent, *parent.parents) if p.exists()), None)
    if existing is not None and (not existing.is_dir() or not os.access(existing, os.W_OK)):
        raise CliError(f"{flag} {path}: cannot write under {existing}")
    return path.resolve()


@contextlib.contextmanager
def remove_on_failure(folder: Path, *, keep: str):
    """Remove ``folder`` (and the empty parents made for it) if the block fails or is interrupted before
    anything matching the glob ``keep`` was written into it; a folder that existed before is left alone."""
    folder = Path(folder).resolve()
    first_existing = next(p for p in (folder, *folder.parents) if p.exists())
    try:
        yield
    except BaseException:
        if first_existing != folder and folder.is_dir() and not any(folder.glob(keep)):
            shutil.rmtree(folder, ignore_errors=True)
            for parent in folder.parents:
                if parent == first_existing or not parent.is_dir() or any(parent.iterdir()):
                    break
                parent.rmdir()
        raise


def claim_run_folder(folder: Path, *, overwrite: bool, resume: Path | None = None) -> None:
    """Refuse an existing non-empty run folder, or with ``overwrite`` delete it.

    Two runs in one folder mix silently: the new run overwrites model_0.pt but keeps the old model_2.pt, appends
    to iterations.jsonl and adds a second event file, and ``evaluate --checkpoint <run>`` then picks the old run's
    latest model while ``exported/policy.onnx`` is the new one's.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise CliError(f"--run-name {folder.name}: {folder} is a file, not a run folder")
    if not folder.is_dir() or not any(folder.iterdir()):
        return
    if not overwrite:
        names = sorted(p.name for p in folder.iterdir())
        shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        raise CliError(f"--run-name {folder.name}: {folder} already holds a run ({shown}); choose another --run-name, "
                       "add --overwrite to delete it first, or continue it with --resume <its folder> and a new "
                       "--run-name")
    if resume is not None and Path(resume).resolve().is_relative_to(folder.resolve()):
        raise CliError(f"--overwrite would delete {resume}, the checkpoint --resume reads; use a new --run-name")
    shutil.rmtree(folder)
    say(f"--overwrite: deleted the earlier run in {folder}")
