"""The interchangeable classes satisfy their typing.Protocol member by member: every method with
the same parameters (names, kinds, defaults; extra ones only with defaults), every property as a
property, a class attribute or an attribute set in __init__. (isinstance on a runtime_checkable
Protocol only checks that the names exist.)"""
import ast
import inspect
import textwrap

import pytest

from rev_core.closed_loop import ClosedLoopPolicy
from rev_ros.rollout.planner import Planner
from rev_ros.rollout.target_player import TargetPlayer


def protocol_members(protocol):
    """{name: 'property' | inspect.Signature} of the members a Protocol declares itself."""
    out = {}
    for name, value in vars(protocol).items():
        if isinstance(value, property):
            out[name] = 'property'
        elif inspect.isfunction(value) and not name.startswith('_'):
            out[name] = inspect.signature(value)
    return out


def init_attributes(cls) -> set:
    """Names assigned as `self.name` (also in tuple targets) in the __init__ of cls and its bases."""
    names = set()
    for klass in cls.__mro__:
        init = vars(klass).get('__init__')
        if not inspect.isfunction(init):
            continue
        tree = ast.parse(textwrap.dedent(inspect.getsource(init)))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store) \
                    and isinstance(node.value, ast.Name) and node.value.id == 'self':
                names.add(node.attr)
    return names


def signature_mismatch(want: inspect.Signature, got: inspect.Signature) -> str | None:
    """Why `got` cannot be called as `want` is, or None."""
    params = list(got.parameters.values())
    wanted = [p for p in want.parameters.values() if p.name != 'self']
    params = [p for p in params if p.name != 'self']
    for i, w in enumerate(wanted):
        if w.kind is w.VAR_KEYWORD:
            if not any(p.kind is p.VAR_KEYWORD for p in params):
                return f'no **{w.name}'
            continue
        if i >= len(params) or params[i].name != w.name:
            return f'parameter {i} should be {w.name!r}'
        if params[i].kind != w.kind:
            return f'{w.name!r} is {params[i].kind.description}, not {w.kind.description}'
        if w.default is not w.empty and params[i].default is params[i].empty:
            return f'{w.name!r} has no default'
        if w.default is not w.empty and params[i].default != w.default:
            return f'{w.name!r} defaults to {params[i].default!r}, not {w.default!r}'
    for extra in params[len(wanted):]:
        if extra.default is extra.empty and extra.kind not in (extra.VAR_POSITIONAL, extra.VAR_KEYWORD):
            return f'extra parameter {extra.name!r} without a default'
    return None


def violations(cls, protocol) -> list:
    problems = []
    attributes = init_attributes(cls)
    for name, want in protocol_members(protocol).items():
        value = inspect.getattr_static(cls, name, None)
        if want == 'property':
            if value is None and name not in attributes and not hasattr(cls, '__getattr__'):
                problems.append(f'{cls.__name__}.{name} missing')
            continue
        if value is None:
            problems.append(f'{cls.__name__}.{name}() missing')
        elif not inspect.isfunction(value):
            problems.append(f'{cls.__name__}.{name} is not a method')
        else:
            why = signature_mismatch(want, inspect.signature(value))
            if why:
                problems.append(f'{cls.__name__}.{name}: {why}')
    return problems


def _policies():
    from rev_core.baselines import DpPolicy, GuidedRevPolicy, WithheldPointPolicy
    from rev_core.policy import RevPolicy
    return [RevPolicy, DpPolicy, GuidedRevPolicy, WithheldPointPolicy]


def _planners():
    from rev_ros.rollout.planner_process import PlannerProcess
    from rev_ros.rollout.planner_thread import PlannerThread
    return [PlannerThread, PlannerProcess]


def _players():
    from rev_ros.nodes.stream_process import StreamProcess, StreamThread
    return [StreamThread, StreamProcess]


@pytest.mark.parametrize('protocol, classes', [(ClosedLoopPolicy, _policies), (Planner, _planners),
                                               (TargetPlayer, _players)], ids=['policy', 'planner', 'player'])
def test_the_classes_satisfy_their_protocol(protocol, classes):
    assert protocol_members(protocol), 'the protocol declares nothing'
    problems = [p for cls in classes() for p in violations(cls, protocol)]
    assert problems == []


def test_the_check_sees_a_wrong_signature():
    class Bad:
        def __init__(self):
            self.busy = False

        def submit(self, obs, kind='plan'):
            pass

        def stop(self, timeout):
            pass

    problems = violations(Bad, Planner)
    assert 'Bad.submit: \'kind\' defaults to \'plan\', not \'step\'' in problems
    assert 'Bad.stop: \'timeout\' has no default' in problems
    assert 'Bad.poll() missing' in problems and 'Bad.done missing' in problems
    assert not any(p.startswith('Bad.busy') for p in problems)
