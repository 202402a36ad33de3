"""The connection-URL parser: every accepted form, and clear errors for the rest."""

from __future__ import annotations

import pytest

from gcs.link import ACCEPTED_FORMS, LinkUrl, LinkUrlError, parse_link_url


class TestParseLinkUrl:
    @pytest.mark.parametrize(("url", "expected"), [
        ("udpin:0.0.0.0:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udpin://0.0.0.0:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udpin://:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udp://:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udpin:127.0.0.1:0", LinkUrl("udpin", "127.0.0.1", 0)),
        ("udpout:127.0.0.1:14580", LinkUrl("udpout", "127.0.0.1", 14580)),
        ("udpout://10.0.0.2:14580", LinkUrl("udpout", "10.0.0.2", 14580)),
        ("tcp:localhost:5760", LinkUrl("tcp", "localhost", 5760)),
        ("tcp://192.168.1.5:5760", LinkUrl("tcp", "192.168.1.5", 5760)),
        ("tcpout://192.168.1.5:5760", LinkUrl("tcp", "192.168.1.5", 5760)),
        ("tcpin:0.0.0.0:4560", LinkUrl("tcpin", "0.0.0.0", 4560)),
        ("tcpin://:4560", LinkUrl("tcpin", "0.0.0.0", 4560)),
        ("udpin:[::]:14540", LinkUrl("udpin", "::", 14540)),
        ("/dev/ttyACM0:921600", LinkUrl("serial", device="/dev/ttyACM0", baud=921600)),
        ("serial:///dev/ttyACM0:921600", LinkUrl("serial", device="/dev/ttyACM0", baud=921600)),
        ("serial:/dev/ttyUSB1:57600", LinkUrl("serial", device="/dev/ttyUSB1", baud=57600)),
        ("COM3:57600", LinkUrl("serial", device="COM3", baud=57600)),
        ("  UDPIN://:14540  ", LinkUrl("udpin", "0.0.0.0", 14540)),
    ])
    def test_that_accepted_forms_parse_to_their_kind_host_port_or_device(self, url: str, expected: LinkUrl) -> None:
        assert parse_link_url(url) == expected

    @pytest.mark.parametrize("url", [
        "", "   ", "udpin:14540", "udpin://0.0.0.0", "udpin:host:port", "udpin:h:70000",
        "udpout:127.0.0.1:0", "tcp::0", "http://example.com:80", "ttyACM0:921600",
        "/dev/ttyACM0", "/dev/ttyACM0:fast", "/dev/ttyACM0:0", "serial://:115200", "udpin:[zz]:1",
    ])
    def test_that_malformed_urls_raise_a_value_error_naming_the_accepted_forms(self, url: str) -> None:
        with pytest.raises(LinkUrlError) as info:
            parse_link_url(url)
        assert isinstance(info.value, ValueError)
        assert ACCEPTED_FORMS in str(info.value)
        assert repr(url) in str(info.value)

    def test_that_str_gives_a_url_that_parses_back_to_the_same_value(self) -> None:
        for text in ("udpin://:14540", "udpout:10.0.0.2:14580", "tcpin:[::1]:4560", "/dev/ttyS0:115200"):
            u = parse_link_url(text)
            assert parse_link_url(str(u)) == u

    def test_that_only_udpin_and_tcpin_listen(self) -> None:
        assert [parse_link_url(u).listens for u in ("udpin::1", "tcpin::1", "udpout::1", "tcp::1")] == [
            True, True, False, False]
