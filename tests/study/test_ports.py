"""The port allocator of the local Ray cluster: one block per cluster, outside the ephemeral
range, bind-tested ports, never a port twice, blocks held against other processes too."""
import socket
import subprocess
import sys
import textwrap

import pytest

from tests.helpers.ports import (CHUNK, EPHEMERAL_DEFAULT, NoFreePorts, PortAllocator,
                                   ephemeral_range, port_is_free)

ONE_CHUNK = {"low": 20000, "high": 20000 + CHUNK - 1}


def test_many_blocks_never_overlap_and_stay_outside_the_ephemeral_range(tmp_path):
    first, last = ephemeral_range()
    allocators = [PortAllocator(62, lock_dir=tmp_path) for _ in range(40)]
    try:
        blocks = [set(range(a.first, a.last + 1)) for a in allocators]
        assert all(len(b) == 2 * CHUNK for b in blocks)
        assert len(set().union(*blocks)) == sum(map(len, blocks))          # no two blocks share a port
        taken = [p for a in allocators for p in a.take(30) + a.take(2) + [a.port()]]
        assert len(taken) == len(set(taken)) == 40 * 33                    # no port handed out twice
        assert all(1024 <= p <= 65535 and not first <= p <= last for p in taken)
        assert all(a.first <= p <= a.last for a in allocators for p in a.take(1))
    finally:
        for a in allocators:
            a.release()


def test_a_busy_port_is_skipped(tmp_path):
    with PortAllocator(CHUNK, lock_dir=tmp_path) as ports:
        with socket.socket() as busy:
            busy.bind(("", ports.first))
            busy.listen()
            assert not port_is_free(ports.first)
            got = ports.take(3)
        assert ports.skipped[0] == ports.first and ports.first not in got
        assert got == [p for p in range(ports.first + 1, ports.last + 1) if p not in ports.skipped][:3]


def test_no_free_block_is_one_clear_error(tmp_path):
    with PortAllocator(CHUNK, lock_dir=tmp_path, **ONE_CHUNK):
        with pytest.raises(NoFreePorts, match=r"no free block of 32 ports in 20000-20031 outside the "
                                              r"ephemeral range \d+-\d+"):
            PortAllocator(CHUNK, lock_dir=tmp_path / "other", **ONE_CHUNK)   # held in this process
    PortAllocator(CHUNK, lock_dir=tmp_path, **ONE_CHUNK).release()           # given back: free again
    with pytest.raises(NoFreePorts, match="no free block"):
        PortAllocator(64, ephemeral=(1024, 65535), lock_dir=tmp_path)        # nothing outside it
    with pytest.raises(NoFreePorts, match="no free block"):
        PortAllocator(2 * CHUNK, lock_dir=tmp_path, **ONE_CHUNK)             # too small a range


def test_a_block_runs_out_with_one_clear_error(tmp_path):
    with PortAllocator(CHUNK, lock_dir=tmp_path) as ports:
        with socket.socket() as busy:
            busy.bind(("", ports.last))
            with pytest.raises(NoFreePorts, match=rf"the port block {ports.first}-{ports.last} has "
                                                  r"no free port left \(\d+ busy\)"):
                ports.take(CHUNK)


def test_a_block_held_by_another_process_is_not_handed_out(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys
        from tests.helpers.ports import PortAllocator
        a = PortAllocator({CHUNK}, lock_dir={str(tmp_path)!r}, low={ONE_CHUNK['low']}, high={ONE_CHUNK['high']})
        print(a.first, flush=True)
        sys.stdin.read()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "20000"
        with pytest.raises(NoFreePorts):
            PortAllocator(CHUNK, lock_dir=tmp_path, **ONE_CHUNK)
    finally:
        holder.communicate("")
    PortAllocator(CHUNK, lock_dir=tmp_path, **ONE_CHUNK).release()   # its end gave the block back


def test_the_ephemeral_range_is_read_or_linux_default(tmp_path):
    (tmp_path / "range").write_text("40000\t50000\n")
    assert ephemeral_range(str(tmp_path / "range")) == (40000, 50000)
    assert ephemeral_range(str(tmp_path / "missing")) == EPHEMERAL_DEFAULT
    with PortAllocator(64, ephemeral=(21000, 65535), lock_dir=tmp_path) as ports:
        assert 20000 <= ports.first and ports.last < 21000
