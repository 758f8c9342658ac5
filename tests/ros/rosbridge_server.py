"""A rosbridge v2 test server on the loopback, with a joint trajectory controller behind it.

It speaks the JSON operations the ``ros`` drivers use (``subscribe``, ``unsubscribe``,
``advertise``, ``publish``, ``send_action_goal``, ``cancel_action_goal``) over a WebSocket on
``127.0.0.1`` (port 0: the system picks a free one). The controller executes each
``FollowJointTrajectory`` goal, or a ``JointTrajectory`` published on its topic, on a simulated
physical robot: per sample it publishes ``/joint_states`` (stamped with the sample's time) and,
on every camera topic someone subscribes to, the frame rendered from the pose reached, by the
very renderer (and seeds) the ``sim`` camera uses. ``CameraInfo`` answers each subscription.

``faults`` injects what the drivers must survive: ``disconnect`` (the server drops every
connection mid-maneuver), ``reject``, ``abort`` (mid-maneuver), ``missing_joint`` (the last
joint never appears in ``/joint_states``), ``encoding`` (frames in ``yuv422``) and
``silent_camera`` (no frame is ever published).
"""

from __future__ import annotations

import asyncio
import base64
import json
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rcmcal.robot.model import RobotModel
from rcmcal.robot.setup import RobotSetup
from rcmcal.sim.scene import CameraSettings, SimulatedCameras, SimulatedRobot

ACTION = "/joint_trajectory_controller/follow_joint_trajectory"
TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
FAULTS = ("disconnect", "reject", "abort", "missing_joint", "encoding", "silent_camera")


class LoopbackRosbridge:
    """The server (see the module docstring); ``joint_map``: URDF joint -> controller joint."""

    def __init__(
        self,
        setup: RobotSetup,
        physical: RobotModel,
        settings: CameraSettings,
        joint_map: Mapping[str, str] | None = None,
        faults: Sequence[str] = (),
    ) -> None:
        unknown = set(faults) - set(FAULTS)
        assert not unknown, unknown
        self.setup, self.faults = setup, set(faults)
        planes = {p.name: p for p in setup.planes(setup.controller())}
        self.scene = SimulatedCameras(setup, SimulatedRobot(physical), planes, settings)
        self.urdf_joints = list(setup.model.joint_names)
        mapping = dict(joint_map or {})
        self.controller_joints = [mapping.get(n, n) for n in self.urdf_joints]
        self.state = np.zeros(len(self.urdf_joints))
        self.goals: list[np.ndarray] = []  #: every trajectory executed (URDF order, rad or m)
        self.canceled: list[str] = []  #: goal ids canceled by a client
        self._subs: dict[str, set[Any]] = {}
        self._clients: set[Any] = set()
        self._cancel: set[str] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self.port = 0

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    # -- lifecycle --------------------------------------------------------------------------

    def __enter__(self) -> LoopbackRosbridge:
        self._thread = threading.Thread(target=self._run, name="loopback-rosbridge", daemon=True)
        self._thread.start()
        assert self._ready.wait(10), "the loopback rosbridge did not start"
        return self

    def __exit__(self, *exc: object) -> None:
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._stopping.set)
        if self._thread is not None:
            self._thread.join(10)

    def _run(self) -> None:
        asyncio.run(self._serve())

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stopping = asyncio.Event()
        async with serve(self._client, "127.0.0.1", 0, max_size=None, compression=None) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stopping.wait()

    # -- the protocol -----------------------------------------------------------------------

    async def _client(self, ws: Any) -> None:
        self._clients.add(ws)
        try:
            async for raw in ws:
                await self._handle(ws, json.loads(raw))
        except Exception:  # noqa: BLE001 - a client that went away
            pass
        finally:
            self._clients.discard(ws)
            for subscribers in self._subs.values():
                subscribers.discard(ws)

    async def _handle(self, ws: Any, msg: dict) -> None:
        op, topic = msg.get("op"), msg.get("topic", "")
        if op == "subscribe":
            self._subs.setdefault(topic, set()).add(ws)
            if topic.endswith("/camera_info"):
                await self._send(
                    ws, {"op": "publish", "topic": topic, "msg": self._camera_info(topic)}
                )
            elif topic == "/joint_states":
                await self._send(ws, self._joint_state_message(self.state, time.time()))
        elif op == "unsubscribe":
            self._subs.get(topic, set()).discard(ws)
        elif op == "publish" and topic == TRAJECTORY_TOPIC:
            asyncio.ensure_future(self._execute(msg["msg"], None, None))
        elif op == "send_action_goal" and msg.get("action") == ACTION:
            asyncio.ensure_future(self._execute(msg["args"]["trajectory"], ws, msg["id"]))
        elif op == "cancel_action_goal":
            self._cancel.add(msg["id"])
            self.canceled.append(msg["id"])

    async def _send(self, ws: Any, msg: dict) -> None:
        try:
            await ws.send(json.dumps(msg))
        except Exception:  # noqa: BLE001 - a client that went away
            pass

    async def _publish(self, topic: str, msg: dict) -> None:
        text = json.dumps({"op": "publish", "topic": topic, "msg": msg})
        for ws in list(self._subs.get(topic, ())):
            try:
                await ws.send(text)
            except Exception:  # noqa: BLE001
                pass

    async def _result(self, ws: Any, goal: str | None, status: int, values: Any, ok: bool) -> None:
        if ws is not None:
            message = {
                "op": "action_result",
                "id": goal,
                "action": ACTION,
                "values": values,
                "status": status,
                "result": ok,
            }
            await self._send(ws, message)

    # -- the controller ---------------------------------------------------------------------

    def _trajectory(self, trajectory: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
        names = list(trajectory.get("joint_names", []))
        if sorted(names) != sorted(self.controller_joints):
            return None
        order = [names.index(n) for n in self.controller_joints]
        points = trajectory["points"]
        q = np.array([[p["positions"][i] for i in order] for p in points], float)
        t = np.array(
            [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in points]
        )
        return t, q

    async def _execute(self, trajectory: Mapping[str, Any], ws: Any, goal: str | None) -> None:
        if not trajectory.get("points"):
            return  # an empty trajectory: stop (nothing is moving between goals here)
        if "reject" in self.faults:
            await self._result(ws, goal, 0, "Action goal was rejected", False)
            return
        parsed = self._trajectory(trajectory)
        if parsed is None:
            values = {"error_code": -2, "error_string": "joint names do not match the controller"}
            await self._result(ws, goal, 6, values, False)
            return
        times, q = parsed
        self.goals.append(q)
        start = time.time()
        for k in range(len(q)):
            if goal in self._cancel:
                await self._result(
                    ws, goal, 5, {"error_code": 0, "error_string": "canceled"}, False
                )
                return
            if k == len(q) // 2 and "disconnect" in self.faults:
                for client in list(self._clients):
                    await client.close()
                return
            if k == len(q) // 2 and "abort" in self.faults:
                values = {"error_code": -4, "error_string": "path tolerance violated"}
                await self._result(ws, goal, 6, values, False)
                return
            await self._sample(q[k], start + times[k])
        await self._result(ws, goal, 4, {"error_code": 0, "error_string": ""}, True)

    async def _sample(self, q: np.ndarray, stamp: float) -> None:
        """The robot at ``q``: its joint states, and each watched camera's frame."""
        self.state = q
        await self._publish("/joint_states", self._joint_state_message(q, stamp)["msg"])
        for plane in self.scene.planes:
            topic = f"/cam_{plane}/image_raw"
            if self._subs.get(topic) and "silent_camera" not in self.faults:
                image = next(self.scene.render(plane, q[None, :]))
                await self._publish(topic, self._image(image, stamp, plane))
        await asyncio.sleep(0)

    def _joint_state_message(self, q: np.ndarray, stamp: float) -> dict:
        names, positions = list(self.controller_joints), [float(v) for v in q]
        if "missing_joint" in self.faults:
            names, positions = names[:-1], positions[:-1]
        msg = {
            "header": _header(stamp, ""),
            "name": names,
            "position": positions,
            "velocity": [],
            "effort": [],
        }
        return {"op": "publish", "topic": "/joint_states", "msg": msg}

    def _image(self, image: np.ndarray, stamp: float, plane: str) -> dict:
        encoding = "yuv422" if "encoding" in self.faults else "mono8"
        h, w = image.shape
        return {
            "header": _header(stamp, f"cam_{plane}"),
            "height": h,
            "width": w,
            "encoding": encoding,
            "is_bigendian": 0,
            "step": w,
            "data": base64.b64encode(np.ascontiguousarray(image).tobytes()).decode("ascii"),
        }

    def _camera_info(self, topic: str) -> dict:
        plane = topic.split("/")[1].removeprefix("cam_")
        model = self.scene.camera_model(plane)
        return {
            "header": _header(time.time(), f"cam_{plane}"),
            "height": model.height,
            "width": model.width,
            "distortion_model": "plumb_bob",
            "d": [float(v) for v in model.dist],
            "k": [float(v) for v in model.K.ravel()],
            "r": [1.0, 0, 0, 0, 1, 0, 0, 0, 1],
            "p": [0.0] * 12,
            "binning_x": 0,
            "binning_y": 0,
            "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
        }


def _header(stamp: float, frame_id: str) -> dict:
    sec, nanosec = divmod(round(stamp * 1e9), 10**9)
    return {"stamp": {"sec": int(sec), "nanosec": int(nanosec)}, "frame_id": frame_id}
