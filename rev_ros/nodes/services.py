"""Client side of the project's std_srvs/Trigger services (/sim/reset, /rev/reset)."""


def call_trigger(client, executor, timeout_s: float = 10.0):
    """Call a std_srvs/Trigger `client`, spinning `executor` until the reply.

    Returns:
        The Trigger.Response.

    Raises:
        TimeoutError: the service is not available, or does not answer, within timeout_s.
    """
    from std_srvs.srv import Trigger
    if not client.wait_for_service(timeout_sec=timeout_s):
        raise TimeoutError(f'service {client.srv_name} not available after {timeout_s} s')
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=timeout_s)
    if not future.done():
        raise TimeoutError(f'service {client.srv_name} did not answer in {timeout_s} s')
    return future.result()
