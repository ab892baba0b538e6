"""Node entry points: init, spin, clean shutdown on SIGINT/SIGTERM, clear start-up errors."""

from __future__ import annotations

import os
import sys
import threading

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor

from ..data import DatasetError
from ..scene import SceneError
from ..models import CheckpointError

#: A start-up value outside a parameter's declared range is refused by rclpy itself.
STARTUP_ERRORS = (CheckpointError, SceneError, DatasetError, FileNotFoundError, ValueError,
                  InvalidParameterValueException)


def print_help(prog: str, doc: str, node_classes) -> None:
    print(f"usage: {prog} [--ros-args -p NAME:=VALUE ...]\n\n{doc.strip()}\n\nparameters:")
    seen, live = {}, set()
    for cls in node_classes:
        seen.update(cls.all_parameters())
        live |= cls.LIVE_PARAMETERS
    for name, (default, description) in seen.items():
        print(f"  {name:16s} {description} (default: {default!r}{'; can be set while running' if name in live else ''})")
    print("\nParameters without 'can be set while running' are read at start-up only. Set them with "
          "-p NAME:=VALUE or --params-file FILE (the shipped config/affordance_predictor.yaml lists them all).")
    print("\nTopics and messages: see the README (ROS 2 interface).")


def _wants_help(args) -> bool:
    argv = sys.argv[1:] if args is None else list(args)
    ros = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    return any(a in ("-h", "--help") for a in argv[:ros])


def run_node(node_cls, args=None) -> int:
    if _wants_help(args):
        print_help(node_cls.__module__.rsplit(".", 1)[-1], sys.modules[node_cls.__module__].__doc__ or "", [node_cls])
        return 0
    rclpy.init(args=args)
    node = None
    try:
        node = node_cls()
        rclpy.spin(node)
    except STARTUP_ERRORS as exc:
        print(f"{node_cls.__name__}: cannot start: {exc}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if not _shut_down():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run_nodes(node_classes, args=None) -> int:
    """Several nodes in one process, multi-threaded: each node is spun by its own
    single-threaded executor in its own thread, and the high-rate mocap subscriptions sit on
    one input node with a thread of its own. rclpy's ``MultiThreadedExecutor`` over all nodes
    (``AFFORDANCE_EXECUTORS=shared``) costs about 5x more per message and roughly doubled the
    predictor's median cycle time under a 120 Hz mocap stream (benchmarks/bench_suite.py)."""
    if _wants_help(args):
        print_help("affordance_suite", "place_node, grasp_node and predictor_node in one process (shared "
                   "parameters).", node_classes)
        return 0
    rclpy.init(args=args)
    nodes, input_node, inputs_executor, inputs_stop, inputs_thread = [], None, None, None, None
    try:
        # Python threads share one interpreter lock: a short switch interval keeps a cycle that
        # runs many small torch calls from waiting 5 ms for the lock after each of them.
        sys.setswitchinterval(float(os.environ.get("AFFORDANCE_SWITCH_INTERVAL_S", "0.0002")))
        input_node = rclpy.create_node("affordance_inputs")
        # The first node owns the validated mocap buffers; the others share them, and the
        # affordance cycles hand their goals to the predictor on one board (``GoalBoard``).
        from ..online.cycle import GoalBoard

        board = GoalBoard()
        nodes = [node_classes[0](input_node=input_node, board=board)]
        nodes += [cls(inputs=nodes[0].inputs, board=board) for cls in node_classes[1:]]
        inputs_executor = _inputs_executor()
        inputs_executor.add_node(input_node)
        inputs_stop = threading.Event()
        inputs_thread = threading.Thread(target=spin_until, args=(inputs_executor, inputs_stop), daemon=True)
        inputs_thread.start()
        if os.environ.get("AFFORDANCE_EXECUTORS", "per-node") == "per-node":
            threads = []
            for n in nodes[1:]:
                ex = SingleThreadedExecutor()
                ex.add_node(n)
                threads.append(threading.Thread(target=_spin_quietly, args=(ex,), daemon=True))
                threads[-1].start()
            executor = SingleThreadedExecutor()
            executor.add_node(nodes[0])
        else:
            executor = MultiThreadedExecutor(num_threads=int(os.environ.get("AFFORDANCE_EXECUTOR_THREADS", "2")))
            for n in nodes:
                executor.add_node(n)
        executor.spin()
    except STARTUP_ERRORS as exc:
        print(f"affordance_suite: cannot start: {exc}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if not _shut_down():
            raise
    finally:
        if inputs_thread is not None:
            # Stop the input executor's thread first: while the C++ executor spins, destroying
            # a node of this context blocks (and it does not leave spin() on shutdown).
            inputs_stop.set()
            inputs_thread.join(timeout=5.0)
            inputs_executor.shutdown()
        for n in nodes + ([input_node] if input_node is not None else []):
            n.destroy_node()
        rclpy.try_shutdown()
    return 0


def _shut_down() -> bool:
    """Whether the default context has been shut down (SIGINT or SIGTERM): a signal that lands
    while an executor builds its next wait set makes rclpy raise ``RCLError`` ("the given context
    is not valid") instead of ``ExternalShutdownException``; that too is a clean stop."""
    return not rclpy.ok()


def _inputs_executor():
    """The executor of the mocap input node (subscriptions only, no timers): rclpy's C++
    ``EventsExecutor`` where this rclpy has it, since it costs a fraction of the Python
    executors' time per message and so leaves the interpreter lock to the cycles;
    ``AFFORDANCE_INPUT_EXECUTOR=single`` selects the ``SingleThreadedExecutor``."""
    if os.environ.get("AFFORDANCE_INPUT_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


def spin_until(executor, stop: threading.Event) -> None:
    """Spin ``executor`` until ``stop`` is set (join the thread before shutting the executor
    down: shut down while another thread sits in its ``spin()``, it may leave that thread
    spinning at full speed)."""
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except (ExternalShutdownException, RuntimeError):
        pass        # the process is shutting down


def _spin_quietly(executor) -> None:
    try:
        executor.spin()
    except (ExternalShutdownException, RuntimeError):
        pass        # the process is shutting down
