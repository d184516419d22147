"""
Fetches a node's parameters through its standard services, asynchronously (the recorder).

The recorder stores the controller's parameters with the run (`puma_fuzzy_ctc.nodes.recorder`).
"""

import time

from puma_fuzzy_ctc.bags.cdr import parameter_value

__all__ = ['ParameterFetch']


class ParameterFetch:
    """
    Lists and gets a node's parameters through its standard services, asynchronously.

    A call not answered within ``timeout`` s is dropped and made again at the next `poll`:
    a service can look ready to the client before its server has matched the client's
    reply reader, and the first request is then never answered (seen once in about 40
    runs: the launcher waited 60 s for the controller's parameters and gave up).
    """

    def __init__(self, node, target, timeout=2.0, clock=time.monotonic):
        from rcl_interfaces.srv import GetParameters, ListParameters
        self._node, self.target = node, target
        self._list = node.create_client(ListParameters, f'{target}/list_parameters')
        self._get = node.create_client(GetParameters, f'{target}/get_parameters')
        self._timeout, self._clock = timeout, clock
        self._pending = None   # (client, future, start time) of the call under way
        self.values = None
        self.retries = 0

    def poll(self):
        """Start the next call if the services are up and none is under way."""
        if self.values is not None:
            return
        if self._pending is not None:
            client, future, start = self._pending
            if self._clock() - start < self._timeout:
                return
            client.remove_pending_request(future)
            self._pending = None
            self.retries += 1
            self._node.get_logger().info(
                f'no answer from {client.srv_name} in {self._timeout:g} s; asking again')
        if not self._list.service_is_ready():
            return
        req = self._list.srv_type.Request()
        req.depth = 0
        self._call(self._list, req, self._listed)

    def _call(self, client, req, done):
        future = client.call_async(req)
        self._pending = (client, future, self._clock())
        future.add_done_callback(done)

    def _listed(self, future):
        if self._pending is None or self._pending[1] is not future:
            return  # a call given up on
        self._pending = None
        result = future.result()
        if result is None or not self._get.service_is_ready():
            return
        names = list(result.result.names)
        req = self._get.srv_type.Request()
        req.names = names
        self._call(self._get, req, lambda f: self._got(names, f))

    def _got(self, names, future):
        if self._pending is None or self._pending[1] is not future:
            return
        self._pending = None
        result = future.result()
        if result is None:
            return
        values = {n: parameter_value(v) for n, v in zip(names, result.values)}
        self.values = {n: v for n, v in values.items() if v is not None}
        self._node.get_logger().info(f'stored the {len(self.values)} parameters of '
                                     f'{self.target}')
        self._node.publish_status()
