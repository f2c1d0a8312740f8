"""Services on the in-process bus: the trigger services of the mode manager ride on these."""

import threading

import pytest

from bar.transport import Bus


def test_a_call_runs_the_handler_with_the_request_and_returns_its_answer() -> None:
    bus = Bus()
    bus.advertise("/double", lambda x: 2 * x)
    assert bus.call("/double", 21) == 42


def test_calling_an_unknown_service_names_the_advertised_ones() -> None:
    bus = Bus()
    bus.advertise("/bar/mode/damp", lambda _: "ok")
    with pytest.raises(LookupError, match=r"/bar/mode/dmap.*'/bar/mode/damp'"):
        bus.call("/bar/mode/dmap")


def test_a_service_name_can_be_advertised_only_once() -> None:
    bus = Bus()
    bus.advertise("/s", lambda _: 1)
    with pytest.raises(ValueError, match="already advertised"):
        bus.advertise("/s", lambda _: 2)
    assert bus.call("/s") == 1


def test_services_can_be_called_from_another_thread() -> None:
    bus = Bus()
    bus.advertise("/whoami", lambda _: threading.get_ident())
    answers: list[int] = []
    worker = threading.Thread(target=lambda: answers.append(bus.call("/whoami")))
    worker.start()
    worker.join(5)
    assert answers == [worker.ident]
    assert bus.services() == ["/whoami"]
