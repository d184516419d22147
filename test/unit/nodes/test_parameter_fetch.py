"""
The recorder's fetch of the controller's parameters asks again when a call goes unanswered.

Fake clients stand in for rclpy's (the fetch only calls ``service_is_ready``,
``call_async`` and ``remove_pending_request``); the clock is a counter, so no test waits.
"""

from types import SimpleNamespace

from rclpy.task import Future

from puma_fuzzy_ctc.nodes.recorder import _ParameterFetch


class _Client:
    def __init__(self, srv_type, name):
        self.srv_type, self.srv_name = srv_type, name
        self.calls, self.removed = [], []

    def service_is_ready(self):
        return True

    def call_async(self, req):
        future = Future()
        self.calls.append((req, future))
        return future

    def remove_pending_request(self, future):
        self.removed.append(future)


class _Node:
    def __init__(self):
        self.clients, self.logged, self.statuses = {}, [], 0

    def create_client(self, srv_type, name):
        self.clients[name.rsplit('/', 1)[-1]] = client = _Client(srv_type, name)
        return client

    def get_logger(self):
        return SimpleNamespace(info=self.logged.append)

    def publish_status(self):
        self.statuses += 1


def _answer_list(future, names):
    from rcl_interfaces.srv import ListParameters
    response = ListParameters.Response()
    response.result.names = names
    future.set_result(response)


def _answer_get(future, values):
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters
    response = GetParameters.Response()
    response.values = [ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
                       for v in values]
    future.set_result(response)


def _fetch():
    now = [0.0]
    node = _Node()
    fetch = _ParameterFetch(node, '/controller', timeout=2.0, clock=lambda: now[0])
    return fetch, node, now


def test_an_unanswered_list_call_is_dropped_and_made_again():
    fetch, node, now = _fetch()
    lister = node.clients['list_parameters']
    fetch.poll()
    assert len(lister.calls) == 1
    now[0] = 1.9
    fetch.poll()                      # still waiting within the timeout
    assert len(lister.calls) == 1
    now[0] = 2.1
    fetch.poll()                      # given up: removed from the client, asked again
    assert lister.removed == [lister.calls[0][1]]
    assert len(lister.calls) == 2 and fetch.retries == 1
    assert 'asking again' in node.logged[-1] and '/controller/list_parameters' in node.logged[-1]
    _answer_list(lister.calls[1][1], ['mode'])
    getter = node.clients['get_parameters']
    assert [list(req.names) for req, _ in getter.calls] == [['mode']]
    _answer_get(getter.calls[0][1], ['lyapunov'])
    assert fetch.values == {'mode': 'lyapunov'} and node.statuses == 1
    now[0] = 100.0
    fetch.poll()                      # stored: no more calls
    assert len(lister.calls) == 2 and len(getter.calls) == 1


def test_a_late_answer_to_a_dropped_call_is_ignored():
    fetch, node, now = _fetch()
    lister = node.clients['list_parameters']
    fetch.poll()
    now[0] = 3.0
    fetch.poll()                      # the first call given up, a second one made
    _answer_list(lister.calls[0][1], ['stale'])   # the first answer comes after all
    assert node.clients['get_parameters'].calls == []
    _answer_list(lister.calls[1][1], ['mode'])
    assert [list(req.names) for req, _ in node.clients['get_parameters'].calls] == [['mode']]


def test_an_unanswered_get_call_starts_over_from_the_list():
    fetch, node, now = _fetch()
    lister, getter = node.clients['list_parameters'], node.clients['get_parameters']
    fetch.poll()
    _answer_list(lister.calls[0][1], ['mode'])
    now[0] = 2.5
    fetch.poll()
    assert getter.removed == [getter.calls[0][1]] and len(lister.calls) == 2
    assert fetch.values is None
