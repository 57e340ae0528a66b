"""Perception in its own process, as in the thesis' server-client set-up (section 3.1, Fig. 3.1).

The server (`lwr perception-server`) hosts a camera-driven policy (the `cnn` by default); the
control loop holds a `RemoteForcing`, which has the policy interface and forwards each call over
ZeroMQ (a REQ socket to the server's ROUTER) on this machine (loopback tcp or ipc). The simulator
renders in the control process, so the frame travels with the request; on the real robot the server
would grab it itself.

Requests and replies are multipart messages of plain bytes (no pickle):

    [b"hello", policy, nonce, proof]   -> [b"ok", {"policy", "crop", "settings"} as JSON, proof of both]
                                          a fresh policy (new episode); crop: [left, top, size, resolution]
                                          of the crop of the frame it perceives (world/camera.py), or null;
                                          settings: the server's `hosted_settings`, which must be the
                                          controller's (its filters run on the server)
    [b"frame", {"shape", "dtype"} as JSON, raw uint8 pixels]   the frame, or that crop of it
                                       -> [b"percept", <3d u, v, confidence] or [b"none"]
    [b"forcing", <2d t, s]             -> [b"forcing", <3d F]
    [b"bye"]                           -> [b"bye"]                          the session ends
    a request the server refuses       -> [b"error", b"refused: " reason]   the client raises
    anything that fails on the server  -> [b"error", message]              the client raises

After the hello every request carries two more parts, its number in the session (8 bytes, rising)
and a tag, and every reply but an error one a tag: HMACs under the session's key, made from the
secret and the hello's nonce (`session_key`, `tag`), over the number and the other parts. The client
takes no percept or forcing term without its request's tag, so a process that binds the endpoint
after the real server died (which the REQ socket's reconnect would reach) moves nothing; an error
reply, authenticated or not, only stops the arm, its text shown as one printable line (`shown`), and
a reply over MAX_REPLY bytes is no reply.

Sessions. The server serves one controller at a time, so no other client can see its percepts or
move its filters. At start it writes a random secret to a file only this user can read (0600, in a
0700 folder of the user's runtime directory, `secret_path`) and removes it when it stops. A hello
with the secret makes its sender (the ZeroMQ routing id) the session's owner, with a fresh policy;
the owner starts its next episode with another hello and ends the session with a bye. Every other
request - a frame, a clock or a bye from anyone else, a hello without the secret, a hello with it
while the owner is active - is refused and counted; the server logs it. A hello with the secret from
another client takes over only once the owner has been silent for `TAKEOVER_AFTER` s (a controller
killed without its bye), so a live run cannot be taken over. Each `RemoteForcing` picks a random
routing id and keeps it across its reconnects, so a reconnect stays the owner.

The secret, the proofs and the tags, and what they protect against: remote_session.py.

Every request has a timeout (zmq poll). A timed-out REQ socket cannot be used again, so it is closed
and a new one opened ("lazy pirate"); its requests carry an id (ZMQ_REQ_CORRELATE), so a late reply
to the abandoned request is dropped, not taken for the next one's. A timeout makes `perceive` return
None (no answer this frame: the perception ages and the gate's watchdog stops the arm once it is
older than its limit), and after one the client holds the last forcing terms without asking again
until the next frame's request has been answered, so a dead server costs one timeout per camera
frame, not one per tick. Forcing terms held longer than `max_hold` raise, so a server that answers
frames but not the clock cannot leave the arm on stale terms either.
"""
from __future__ import annotations

import contextlib
import hmac
import json
import math
import os
import secrets
import struct
import time
from collections.abc import Callable
from dataclasses import asdict

import numpy as np
import zmq

from perception.outputs import differences

from ..config import SweepConfig
from ..world.camera import Crop
from .base import Observation, Percept, Policy
from .frame_wire import decode_frame, encode_frame
from .remote_session import (DEFAULT_ENDPOINT, RemotePerceptionError, check_endpoint, check_free, lock_endpoint,
                             proof, read_secret, secret_path, session_key, tag, write_secret)

DEFAULT_TIMEOUT = 0.1   # s per request: half the watchdog's 0.2 s, a few hundred times a frame's round trip
CONNECT_TIMEOUT = 1.0   # s the start-up check waits for a server
POLL_MS = 100           # how often the server looks at its stop flag
TAKEOVER_AFTER = 3.0    # s an owner may be silent before another controller with the secret takes over
MAX_PART = 64 << 20     # bytes of one message part the server accepts (a 4K RGB frame is 25 MB)
MAX_REPLY = 1 << 20     # bytes of a reply the client accepts (the largest, the hello's, is under 1 kB)
MAX_ERROR_SHOWN = 300   # characters of an error reply shown
MAX_POSITION = 1.5      # |u|, |v| of a percept (normalized: the frame spans [-1, 1]; filters may lead a little)
_PERCEPT = struct.Struct("<3d")
_CLOCK = struct.Struct("<2d")
_NUMBER = struct.Struct(">Q")


def hosted_settings(config: SweepConfig) -> dict:
    """The settings of `config` that shape what a hosted policy answers: its on-line filters and the
    crop it perceives (JSON values)."""
    return json.loads(json.dumps({"filter": asdict(config.filter), "crop_render": config.crop_render}))


def shown(parts: list[bytes]) -> str:
    """An error reply's text as it may go into a log: one line of printable characters, cut short."""
    text = parts[0].decode("utf-8", "replace") if parts else "(no message)"
    return "".join(c if c.isprintable() else "?" for c in text[:MAX_ERROR_SHOWN])


class PerceptionServer:
    """Answers the hello, frame, clock and bye requests of one controller with a camera-driven policy
    made by `make_policy()`; refuses everyone else (see the module docstring).

    `make_policy` is called at start (so a missing weights file fails at once) and again at every
    hello, so each episode starts with fresh filters. At start the policy also sees one blank frame
    (or crop) of the size it perceives: a process's first inference pays torch's lazy set-up (~0.1 s
    here), longer than a request's timeout. The secret file (`secret_path`) is written once the endpoint is bound,
    and removed by `close`.
    """

    def __init__(self, endpoint: str, make_policy: Callable[[], object], takeover_after: float = TAKEOVER_AFTER,
                 settings: dict | None = None):
        self.endpoint = check_endpoint(endpoint)
        check_free(self.endpoint)
        self.make_policy, self.settings = make_policy, settings
        self.takeover_after = takeover_after
        self.policy = self._new_policy()
        crop = self.policy.crop
        # a blank frame may well be "object lost": only the set-up cost matters here
        with contextlib.suppress(Exception):
            self.policy.perceive(np.zeros((480, 640, 3) if crop is None else (crop.resolution,) * 2 + (3,), np.uint8))
        self.policy = self._new_policy()
        self.image = None
        self.owner, self._owner_seen = None, 0.0  # the routing id of the session's controller, its last request
        self.counts = {"episodes": 0, "frames": 0, "forcing": 0, "errors": 0, "refused": 0}
        self._key, self._number = None, -1  # the session's key and its last request's number
        self.secret_path = secret_path(self.endpoint)
        try:
            self._lock = lock_endpoint(self.secret_path)
        except ValueError as exc:
            raise ValueError(f"perception server cannot listen on {self.endpoint}: {exc}") from None
        self._socket = zmq.Context.instance().socket(zmq.ROUTER)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.setsockopt(zmq.ROUTER_HANDOVER, 1)  # a reconnected client (same id) replaces its old pipe
        self._socket.setsockopt(zmq.MAXMSGSIZE, MAX_PART)  # a larger part disconnects its sender
        try:
            self._socket.bind(self.endpoint)
            self._secret = write_secret(self.secret_path)
        except (zmq.ZMQError, ValueError) as exc:
            self._socket.close()
            os.close(self._lock)
            if isinstance(exc, ValueError):
                raise
            raise ValueError(f"perception server cannot listen on {self.endpoint}: {exc}") from None

    def _new_policy(self):
        policy = self.make_policy()
        if not policy.uses_camera:
            raise ValueError(f"policy {policy.name!r} does not look at the camera; the perception server "
                             "hosts camera-driven policies")
        return policy

    def _refuse(self, reason: str) -> list[bytes]:
        self.counts["refused"] += 1
        return [b"error", f"refused: {reason}".encode()]

    def _hello(self, client: bytes, request: list[bytes]) -> list[bytes]:
        if len(request) != 4 or not 16 <= len(request[2]) <= 64 or \
                not hmac.compare_digest(request[3], proof(self._secret, b"controller", request[2])):
            return self._refuse("wrong or missing secret")
        silent = time.monotonic() - self._owner_seen
        if self.owner not in (None, client) and silent <= self.takeover_after:
            return self._refuse(f"busy: serving another controller (its last request {silent:.1f} s ago)")
        self.policy, self.image = self._new_policy(), None
        self.owner, self._owner_seen = client, time.monotonic()
        self._key, self._number = session_key(self._secret, request[2]), -1
        self.counts["episodes"] += 1
        crop = self.policy.crop
        hosted = {"policy": self.policy.name, "settings": self.settings,
                  "crop": None if crop is None else [crop.left, crop.top, crop.size, crop.resolution]}
        body = json.dumps(hosted).encode()   # proved with the nonce: a relay cannot change what it states
        return [b"ok", body, proof(self._secret, b"server", request[2] + b":" + body)]

    def handle(self, client: bytes, request: list[bytes]) -> list[bytes]:
        """The reply to `client` (a routing id); whatever the policy or the request does wrong comes
        back as an error message."""
        try:
            kind = request[0] if request else b""
            if kind == b"hello":
                return self._hello(client, request)
            if client != self.owner:
                return self._refuse("not this session's controller (a hello with the secret comes first)")
            request, number = self._signed(request)
            if request is None:
                return self._refuse("a request without this session's tag, or out of order")
            self._owner_seen = time.monotonic()
            reply = self._answer(request)
            return reply + [tag(self._key, b"reply", number, reply)]
        except Exception as exc:  # the server outlives a bad request; the client stops its arm
            self.counts["errors"] += 1
            return [b"error", f"{type(exc).__name__}: {exc}".encode()]

    def _signed(self, request: list[bytes]) -> tuple[list[bytes] | None, bytes]:
        """The request less its number and tag, and its number; None if the tag is not the session's
        or the number is not above the last one's (a request replayed)."""
        if len(request) < 3 or len(request[-2]) != _NUMBER.size:
            return None, b""
        *parts, number, mark = request
        if not hmac.compare_digest(mark, tag(self._key, b"request", number, parts)) or \
                _NUMBER.unpack(number)[0] <= self._number:
            return None, number
        self._number = _NUMBER.unpack(number)[0]
        return parts, number

    def _answer(self, request: list[bytes]) -> list[bytes]:
        """The owner's authenticated request answered (an exception: an error reply)."""
        kind = request[0]
        if kind == b"forcing" and len(request) == 2:
            t, s = _CLOCK.unpack(request[1])
            self.counts["forcing"] += 1
            F = np.asarray(self.policy.forcing(Observation(t, s, self.image, np.full(2, np.nan))), dtype=float)
            if F.shape != (3,) or not np.all(np.isfinite(F)):
                raise ValueError(f"non-finite or malformed forcing {F}")
            return [b"forcing", F.astype("<f8").tobytes()]
        if kind == b"frame" and len(request) == 3:
            self.counts["frames"] += 1
            self.image = decode_frame(request[1], request[2])
            percept = self.policy.perceive(self.image)
            if percept is None:
                return [b"none"]
            u, v = (float(x) for x in percept.position)
            return [b"percept", _PERCEPT.pack(u, v, float(percept.confidence))]
        if kind == b"bye" and len(request) == 1:
            self.owner = None
            return [b"bye"]
        raise ValueError(f"unknown request {[part[:16] for part in request]}")

    def summary(self) -> str:
        c = self.counts
        return (f"{c['episodes']} episodes, {c['frames']} frames, {c['forcing']} forcing requests, "
                f"{c['errors']} errors, {c['refused']} refused")

    def serve(self, should_stop: Callable[[], bool] = lambda: False, log: Callable[[str], None] | None = None,
              every: int = 300) -> None:
        """Answer requests until `should_stop()`; `log` gets a line per hello and per `every` frames,
        and one per refusal (but only every `every`th of a run of the same client's same refused request)."""
        refused_last = None
        while not should_stop():
            if not self._socket.poll(POLL_MS, zmq.POLLIN):
                continue
            message = self._socket.recv_multipart()  # [routing id, (request id,) b"", request...]
            try:
                split = message.index(b"", 1) + 1
            except ValueError:
                continue  # no envelope: not a REQ socket's request, nothing to answer
            client, request = message[0], message[split:]
            reply = self.handle(client, request)
            self._socket.send_multipart(message[:split] + reply)
            if log is None:
                continue
            if reply[0] == b"error" and reply[1].startswith(b"refused: "):
                if (client, request[:1]) != refused_last or self.counts["refused"] % every == 0:
                    log(f"refused client {client.hex()[:16]}: {reply[1][9:].decode()} "
                        f"({self.counts['refused']} refused so far)")
                refused_last = client, request[:1]
            elif request[:1] == [b"hello"] or (request[:1] == [b"frame"] and self.counts["frames"] % every == 0):
                log(self.summary())

    def close(self) -> None:
        self._socket.close()
        self.secret_path.unlink(missing_ok=True)   # this server's own: it held the endpoint's lock
        os.close(self._lock)


class RemoteForcing(Policy):
    """The policy interface of a policy hosted by a perception server at `endpoint`.

    Construction is the start-up check: the server's secret file must be there (`read_secret`), and
    a hello with it must be answered within `connect_timeout` by a server hosting `policy` that
    makes this client its session's controller, with `settings` (hosted_settings; None: not
    checked); `close` ends the session.
    """

    uses_camera = True

    def __init__(self, endpoint: str = DEFAULT_ENDPOINT, policy: str = "cnn", timeout: float = DEFAULT_TIMEOUT,
                 connect_timeout: float = CONNECT_TIMEOUT, max_hold: float = 0.2, settings: dict | None = None):
        self.endpoint = check_endpoint(endpoint)
        for field, value in (("timeout", timeout), ("connect_timeout", connect_timeout), ("max_hold", max_hold)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RemoteForcing {field} must be a positive number of seconds, got {value!r}")
        secret = read_secret(self.endpoint)
        self.name = f"{policy} (remote)"
        self.timeout, self.max_hold = float(timeout), float(max_hold)
        self.timeouts = 0  # requests that went unanswered
        self.F = np.zeros(3)
        self.position, self.confidence = np.zeros(2), 0.0
        self._down = False  # a request timed out: hold F, retry at the next frame
        self._held_since = None
        self._socket = None
        self._key = None   # the session's, once the server has proved the secret
        self._id = secrets.token_hex(8).encode()  # the routing id the server knows its controller by
        nonce = secrets.token_hex(16).encode()
        try:
            reply = self._request([b"hello", policy.encode(), nonce, proof(secret, b"controller", nonce)],
                                  connect_timeout)
        except RemotePerceptionError:  # refused: no session to end
            self._drop()
            raise
        if reply is None:
            raise RemotePerceptionError(
                f"no perception server answered at {self.endpoint} within {connect_timeout:g} s; start one with "
                f"'lwr perception-server --endpoint {self.endpoint} --policy {policy}'")
        if len(reply) != 3 or not hmac.compare_digest(reply[2], proof(secret, b"server", nonce + b":" + reply[1])):
            self._drop()
            raise RemotePerceptionError(f"the process answering at {self.endpoint} does not hold the secret: it is "
                                        "not the perception server that wrote it (a stale secret, a planted server?)")
        self._key, self._number = session_key(secret, nonce), 0
        hosted = json.loads(reply[1])
        if hosted["policy"] != policy:
            self.close()
            raise RemotePerceptionError(f"the perception server at {self.endpoint} hosts the {hosted['policy']!r} "
                                        f"policy, not {policy!r}")
        changed = [] if settings is None else differences(hosted.get("settings") or {}, settings)
        if changed:
            self.close()
            raise RemotePerceptionError(f"the perception server at {self.endpoint} runs other settings than this "
                                        f"controller: {'; '.join(changed[:3])} (start it with this --config)")
        self.crop = self._hosted_crop(hosted.get("crop"))

    def _hosted_crop(self, crop) -> Crop | None:
        """The crop the hosted policy perceives, as its server states it (in the proved hello reply)."""
        if crop is None:
            return None
        try:
            return Crop(*crop)
        except (TypeError, ValueError) as exc:
            self.close()
            raise RemotePerceptionError(f"perception server at {self.endpoint}: bad crop {crop!r}: {exc}") from None

    def _request(self, frames: list, timeout: float) -> list[bytes] | None:
        """The reply, or None after `timeout` s (the socket is then replaced); an error reply raises."""
        if self._socket is None:
            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.setsockopt(zmq.ROUTING_ID, self._id)  # a reconnect stays the session's controller
            self._socket.setsockopt(zmq.REQ_CORRELATE, 1)  # a late reply to an abandoned request is dropped
            self._socket.setsockopt(zmq.MAXMSGSIZE, MAX_REPLY)  # every reply is small; a bigger one is no reply
            self._socket.connect(self.endpoint)
        try:
            self._socket.send_multipart(frames, flags=zmq.NOBLOCK)
            answered = self._socket.poll(int(math.ceil(timeout * 1000)), zmq.POLLIN)
        except zmq.Again:
            answered = False
        if not answered:
            self.timeouts += 1
            self._drop()  # a REQ socket waiting for a reply accepts no new request: start a fresh one
            return None
        reply = self._socket.recv_multipart()
        if reply[0] == b"error":   # unauthenticated: it may stop the arm, but not write lines into its log
            raise RemotePerceptionError(f"perception server at {self.endpoint}: {shown(reply[1:2])}")
        return reply

    def _call(self, parts: list[bytes]) -> list[bytes] | None:
        """A request of the session, numbered and tagged, and its reply less its tag (None: no answer
        in time); a reply without this request's tag raises: it is not from this session's server."""
        self._number += 1
        number = _NUMBER.pack(self._number)
        reply = self._request([*parts, number, tag(self._key, b"request", number, parts)], self.timeout)
        if reply is None:
            return None
        if len(reply) < 2 or not hmac.compare_digest(reply[-1], tag(self._key, b"reply", number, reply[:-1])):
            raise RemotePerceptionError(f"a reply at {self.endpoint} without this session's tag: not the perception "
                                        "server this session began with (it died, and another process took its "
                                        "place?)")
        return reply[:-1]

    def perceive(self, image: np.ndarray) -> Percept | None:
        """The hosted policy's percept of this frame (or crop), or None when the server did not answer in time."""
        reply = self._call([b"frame", *encode_frame(image)])
        self._down = reply is None
        if reply is None or reply[0] == b"none":
            return None
        if reply[0] != b"percept" or len(reply) != 2:
            raise RemotePerceptionError(f"perception server at {self.endpoint}: unexpected reply {reply[0]!r}")
        u, v, confidence = _PERCEPT.unpack(reply[1])
        if not (abs(u) <= MAX_POSITION and abs(v) <= MAX_POSITION and 0.0 <= confidence <= 1.0):
            raise RemotePerceptionError(f"perception server at {self.endpoint}: a percept out of range (u, v, "
                                        f"confidence) = {(u, v, confidence)}")
        self.position, self.confidence = np.array([u, v]), confidence
        return Percept(self.position, confidence)

    def forcing(self, obs: Observation) -> np.ndarray:
        """The hosted policy's forcing terms at obs.s; the last ones (held) while the server is silent."""
        reply = None if self._down else self._call([b"forcing", _CLOCK.pack(obs.t, obs.s)])
        if reply is None:
            self._down = True
            self._held_since = obs.t if self._held_since is None else self._held_since
            if obs.t - self._held_since > self.max_hold:
                raise RemotePerceptionError(f"no forcing terms from the perception server at {self.endpoint} "
                                            f"for {obs.t - self._held_since:.3f} s")
            return self.F
        if reply[0] != b"forcing" or len(reply) != 2 or len(reply[1]) != 24:
            raise RemotePerceptionError(f"perception server at {self.endpoint}: unexpected reply {reply[0]!r}")
        self._held_since = None
        self.F = np.frombuffer(reply[1], dtype="<f8").astype(float)
        return self.F

    def close(self) -> None:
        """End the session with a bye (the next controller need not wait `TAKEOVER_AFTER`), if the
        server was still answering, and close the socket."""
        if self._socket is not None and self._key is not None:
            with contextlib.suppress(RemotePerceptionError):
                self._call([b"bye"])
        self._drop()

    def _drop(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None
