"""Issue 13 section 3: the link's bookkeeping is exact (flags memory, reserved flag bits, loss counts)."""

import gc
import json
import tracemalloc

from gripsense.protocol import generated as g
from gripsense.protocol.codec import fields_to_json
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame

from scripted_peer import identify_fields


def _identify_frame(build_options: int) -> bytes:
    return encode_frame("identify_response", dict(identify_fields(), build_options=build_options), 1,
                        int(g.FrameFlag.REPLY))


def test_decoding_distinct_build_options_keeps_memory_flat():
    # Every frame carries a new combination of bits (unknown high bits + simulated). Python's IntFlag
    # made and cached a pseudo-member for each: about 7.9 MB per 20k frames, 80 MB per 200k.
    frames = [_identify_frame((i << 4) | int(g.BuildOption.SIMULATED)) for i in range(1, 20_011)]
    decoder = FrameDecoder()
    for f in frames[:10]:
        decoder.feed(f)
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for f in frames[10:]:
            decoder.feed(f)
        gc.collect()
        growth = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert decoder.stats.frames_ok == 20_010
    assert growth < 100_000, f"memory grew by {growth} bytes over 20k distinct build_options"


def test_decoded_build_options_keep_the_interface_callers_use():
    opts = int(g.BuildOption.SIMULATED | g.BuildOption.WATCHDOG) | 0x100  # one bit no build names
    [item] = FrameDecoder().feed(_identify_frame(opts))
    assert isinstance(item, DecodedFrame)
    v = item.message["build_options"]
    assert v == opts and int(v) == opts and isinstance(v, int)
    assert g.BuildOption.SIMULATED in v and g.BuildOption.WATCHDOG in v and g.BuildOption.DEBUG_LOG not in v
    assert "simulated" in v and "pressure_sensor" not in v
    assert list(v) == [g.BuildOption.WATCHDOG, g.BuildOption.SIMULATED]
    assert g.BuildOption.SIMULATED in g.BuildOption(v)  # tests/firmware build an IntFlag from it
    assert fields_to_json(item.message.fields)["build_options"] == ["watchdog", "simulated"]
    assert json.loads(json.dumps(item.message.fields))["build_options"] == opts
    # and it encodes back to the same frame
    assert encode_frame("identify_response", item.message.fields, 1, int(g.FrameFlag.REPLY)) == _identify_frame(opts)
