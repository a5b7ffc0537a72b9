"""One poller per app feeds every event stream (issue #13): one store query per poll for all
the open streams, a wake-up only for the streams whose procedure has new events, and no
poller once no stream follows."""

import asyncio
import threading

from opsynth.service.api.events import EventStreams
from opsynth.service.storage import Status, Store


class Source:
    """The store as the poller sees it: the first query learns where the events are, the
    second finds one of procedure b, then nothing more."""

    def __init__(self) -> None:
        self.calls: list[int | None] = []
        self.go = threading.Event()  # the second query waits for the test to have read

    def new_events(self, after: int | None) -> tuple[int, set[str]]:
        self.calls.append(after)
        if len(self.calls) == 2:
            self.go.wait(30)
            return 6, {"b"}
        return (5, set()) if after is None else (after if after > 5 else 6, set())


def in_a_thread(coro) -> list:
    # an event loop of its own: one may already run in this thread (Playwright's)
    answer: list = []
    runner = threading.Thread(target=lambda: answer.append(asyncio.run(coro)))
    runner.start()
    runner.join(60)
    return answer


def test_one_poller_wakes_only_the_streams_with_new_events() -> None:
    streams = EventStreams(max_streams=8, keepalive_s=15.0)
    source = Source()

    async def follow() -> tuple:
        with (
            streams.follow("a", 0.01, source) as a,
            streams.follow("b", 0.01, source) as b,
            streams.follow("c", 0.5, source) as c,
        ):
            # the first query: every stream reads once
            first = [await f.wait(30) for f in (a, b, c)]
            source.go.set()
            news_for_b = await b.wait(30)
            polls = streams.polls
            # a is never woken again (timeouts here only bound the test)
            a_again = await a.wait(0.2)
            return first, news_for_b, polls, a_again

    ((first, news_for_b, polls, a_again),) = in_a_thread(follow())
    assert first == [True, True, True] and news_for_b is True and a_again is False
    assert polls >= 2 and source.calls[:2] == [None, 5]  # one query per poll, for all three
    assert all(after == 6 for after in source.calls[2:])
    poller = streams._poller
    if poller is not None:
        poller.join(30)
    assert streams._poller is None  # no stream follows: the poller has ended


def test_close_ends_the_poller_and_wakes_its_followers() -> None:
    streams = EventStreams(max_streams=8, keepalive_s=15.0)

    async def follow() -> bool:
        with streams.follow("a", 3600.0, Source()) as a:
            asyncio.get_running_loop().call_soon(threading.Thread(target=streams.close).start)
            return await a.wait(3600.0)

    assert in_a_thread(follow()) == [True]
    assert streams.closing


def test_the_store_tells_which_procedures_have_new_events(tmp_path) -> None:
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    assert store.new_events(None) == (0, set())
    one, two = store.create({}).id, store.create({}).id
    store.claim(one)
    newest, _ = store.new_events(None)
    store.update(one, Status.TRAINING)
    store.add_event(two, "progress", {"timesteps": 1})
    later, changed = store.new_events(newest)
    assert later == newest + 2 and changed == {one, two}
    assert store.new_events(later) == (later, set())
