"""fivelink.records.fast_init: the same record as the frozen dataclass it replaces the
``__init__`` of (signature, defaults, fresh factory values, __post_init__, frozen, eq, replace,
pickle), and the refusals."""

from __future__ import annotations

import dataclasses
import inspect
import pickle
from dataclasses import FrozenInstanceError, InitVar, dataclass, field

import pytest

from fivelink.problem import StressProblem
from fivelink.reactions import JointReaction
from fivelink.records import fast_init
from fivelink.solution import Solution
from fivelink.statics import AppliedLoad
from fivelink.study import Outcome


def _pair():
    def make():
        @dataclass(frozen=True)
        class Rec:
            a: int
            b: str = "b"
            c: list = field(default_factory=list)
            d: float = field(default=2.5, repr=False)

            def __post_init__(self) -> None:
                object.__setattr__(self, "a", self.a * 10)

        return Rec

    plain = make()
    return plain, fast_init(make())


def test_the_same_record_as_the_dataclass():
    plain, fast = _pair()
    assert str(inspect.signature(plain.__init__)) == str(inspect.signature(fast.__init__))
    for args, kwargs in (((1,), {}), ((1, "x", [3]), {"d": 1.0}), ((), {"a": 2, "c": [1]})):
        p, f = plain(*args, **kwargs), fast(*args, **kwargs)
        assert dataclasses.asdict(p) == dataclasses.asdict(f) and repr(p)[3:] == repr(f)[3:]
    one, two = fast(1), fast(1)
    assert one.c is not two.c and one == two and one.a == 10  # fresh factory; __post_init__
    with pytest.raises(FrozenInstanceError):
        one.a = 3  # type: ignore[misc]
    again = dataclasses.replace(one, b="y")
    assert again.b == "y" and again.a == 100  # replace re-runs __post_init__, as the dataclass's
    with pytest.raises(TypeError):
        fast()  # a required field


def test_refusals():
    @dataclass
    class Mutable:
        a: int

    @dataclass(frozen=True)
    class WithInitVar:
        a: int
        extra: InitVar[int] = 0

    @dataclass(frozen=True, kw_only=True)
    class KeywordOnly:
        a: int

    @dataclass(frozen=True)
    class Late:
        a: int
        b: int = field(init=False, default=0)

    @dataclass(frozen=True, slots=True)
    class Slotted:
        a: int

    for cls in (Mutable, WithInitVar, KeywordOnly, Late, Slotted):
        with pytest.raises(TypeError, match="fast_init"):
            fast_init(cls)


@pytest.mark.parametrize("cls", [StressProblem, AppliedLoad, Solution, JointReaction, Outcome])
def test_the_rich_paths_records_keep_their_dataclass_signature(cls):
    names = [f.name for f in dataclasses.fields(cls)]
    assert list(inspect.signature(cls.__init__).parameters)[1:] == names


def test_an_outcome_pickles_and_compares(paths, task_postures):
    import fivelink as fl

    out = fl.run_posture(paths, task_postures["key-pinch"])
    r = out.reactions["cmc"]
    back = pickle.loads(pickle.dumps(r))
    assert back.name == "cmc" and (back.force == r.force).all()
    with pytest.raises(FrozenInstanceError):
        out.solution.problem.load_n = 3.0  # type: ignore[misc]
