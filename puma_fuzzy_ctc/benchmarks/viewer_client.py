"""
A Foxglove WebSocket client for ``bench loop --foxglove``: a viewer connected during a run.

`ViewerClient` connects (``foxglove.sdk.v1``) to the live view on 127.0.0.1:``port`` in a
thread, subscribes to every channel advertised and takes every message until closed, so
the view does all the work a connected Foxglove app would make it do. ``messages`` counts
the message frames per topic. Needs ``websockets`` (a test dependency).
"""

import json
import threading
import time

__all__ = ['ViewerClient', 'viewer_for', 'viewer_figures']


class ViewerClient:
    """Context manager: a subscribed viewer in a background thread."""

    def __init__(self, port, connect_timeout=120.0):
        self.port, self.connect_timeout = int(port), connect_timeout
        self.messages = {}
        self.error = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=10)

    def _connect(self):
        from websockets.sync.client import connect
        end = time.monotonic() + self.connect_timeout
        while not self._stop.is_set() and time.monotonic() < end:
            try:
                return connect(f'ws://127.0.0.1:{self.port}',
                               subprotocols=['foxglove.sdk.v1'], open_timeout=10)
            except OSError:
                time.sleep(0.2)
        return None

    def _run(self):
        from websockets.exceptions import ConnectionClosedOK
        try:
            ws = self._connect()
            if ws is None:
                self.error = f'no live view on port {self.port}'
                return
            with ws:
                self._take(ws)
        except ConnectionClosedOK:
            pass   # the view stopped with the run: the normal end
        except Exception as exc:  # noqa: BLE001 - reported with the figures
            self.error = f'{type(exc).__name__}: {exc}'

    def _take(self, ws):
        topics, next_id = {}, 0
        while not self._stop.is_set():
            try:
                msg = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            if isinstance(msg, bytes):
                if msg[0] == 1:   # message data: opcode, subscription id, log time, payload
                    topic = topics[int.from_bytes(msg[1:5], 'little')]
                    self.messages[topic] = self.messages.get(topic, 0) + 1
                continue
            data = json.loads(msg)
            if data.get('op') == 'advertise':
                subs = []
                for channel in data['channels']:
                    topics[next_id] = channel['topic']
                    subs.append({'id': next_id, 'channelId': channel['id']})
                    next_id += 1
                ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))


def viewer_for(port, extra):
    """
    Return a viewer of the live view on ``port``, added to ``extra`` (NodeSpecs), or none.

    ``port`` None: a null context (no view, no viewer); ``bench loop`` without
    ``--foxglove``.
    """
    import contextlib
    if port is None:
        return contextlib.nullcontext()
    from puma_fuzzy_ctc.graph.launcher import foxglove_view_spec
    extra.append(foxglove_view_spec(port))
    return ViewerClient(port)


def viewer_figures(viewer):
    """Return the figures of a viewer (empty for none): messages taken, of them states."""
    if viewer is None:
        return {}
    return {'viewer_messages': sum(viewer.messages.values()),
            'viewer_joint_states': viewer.messages.get('/joint_states', 0),
            'viewer_error': viewer.error or ''}
