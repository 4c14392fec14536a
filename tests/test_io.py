"""Recordings and files: round trips per format, files of the rpc3-file package, bad files."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from torchrr import io
from torchrr.io import FileFormatError, rpc3_format
from torchrr.recording import Recording
from torchrr.rig import QuarterCar

F64 = torch.float64


def recording(batch: int = 1, channels: int = 3, m: int = 1500, fs: float = 512.0) -> Recording:
    g = torch.Generator().manual_seed(0)
    data = torch.randn(batch, channels, m, dtype=F64, generator=g)
    names = tuple(f"ch{i}" for i in range(channels))
    return Recording(data, fs, names, tuple(f"u{i}" for i in range(channels)))


def assert_same(back: Recording, rec: Recording, atol: float = 0.0) -> None:
    assert back.fs == pytest.approx(rec.fs, rel=1e-12)
    assert back.channels == rec.channels and back.units == rec.units
    assert back.data.dtype == F64 and back.data.shape == rec.data.shape
    torch.testing.assert_close(back.data, rec.data, rtol=0, atol=atol)


# -- Recording ------------------------------------------------------------------------------


def test_recording_select_convert_and_check_against_a_rig():
    rec = Recording(torch.zeros(2, 3, 50, dtype=F64), 100.0, ("a", "b", "c"), ("m", "N", "s"))
    sub = rec.select(["c", "a"])
    assert sub.channels == ("c", "a") and sub.units == ("s", "m") and sub.data.shape == (2, 2, 50)
    assert rec.to(torch.float32).data.dtype == torch.float32
    assert rec.duration == pytest.approx(0.5)
    with pytest.raises(ValueError, match="No channel 'd'; channels: a, b, c"):
        rec.select("d")
    rig = QuarterCar(fs=100.0, sensors=("sprung_acc", "spring_defl"))
    z = Recording(torch.zeros(1, 2, 50, dtype=F64), 100.0, ("spring_defl", "sprung_acc"))
    with pytest.raises(ValueError, match="select them in the rig's order"):
        z.check_responses(rig)
    assert z.select(rig.sensors).check_responses(rig).channels == rig.sensors
    with pytest.raises(ValueError, match="never|resample it explicitly"):
        Recording(torch.zeros(1, 1, 50, dtype=F64), 512.0, ("u",)).check_drives(rig)
    with pytest.raises(ValueError, match="takes 1 drive"):
        Recording(torch.zeros(1, 2, 50, dtype=F64), 100.0, ("u", "v")).check_drives(rig)


def test_recording_refuses_bad_metadata():
    data = torch.zeros(1, 2, 10, dtype=F64)
    with pytest.raises(ValueError, match="2 channel\\(s\\) but 1 name"):
        Recording(data, 10.0, ("a",))
    with pytest.raises(ValueError, match="repeated: a"):
        Recording(data, 10.0, ("a", "a"))
    with pytest.raises(ValueError, match="must not be empty"):
        Recording(data, 10.0, ("a", ""))
    with pytest.raises(ValueError, match="unit"):
        Recording(data, 10.0, ("a", "b"), ("m",))
    with pytest.raises(TypeError, match="float32 or float64"):
        Recording(data.half(), 10.0, ("a", "b"))
    with pytest.raises(ValueError, match="fs"):
        Recording(data, -1.0, ("a", "b"))
    with pytest.raises(ValueError, match="3-D"):
        Recording(data[0], 10.0, ("a", "b"))


def test_reconstructor_fits_on_recordings():
    from torchrr import ResponseReconstructor
    from torchrr.nn import Ridge

    g = torch.Generator().manual_seed(1)
    u = torch.randn(1, 1, 400, dtype=F64, generator=g)
    z = torch.cat([u, u.cumsum(-1) / 50], 1)
    ur, zr = Recording(u, 50.0, ("u",)), Recording(z, 50.0, ("a", "b"))
    a = ResponseReconstructor(10, Ridge(0.1)).fit(ur, zr)
    b = ResponseReconstructor(10, Ridge(0.1)).fit(u, z)
    assert torch.equal(a(z), b(z))


# -- round trips ----------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".mat", ".h5", ".hdf5", ".tdms"])
def test_round_trip_is_exact(tmp_path, suffix):
    rec = recording()
    assert_same(io.load(io.save(tmp_path / f"r{suffix}", rec)), rec)


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".h5"])
def test_round_trip_of_several_recordings(tmp_path, suffix):
    rec = recording(batch=3, channels=2, m=200)
    assert_same(io.load(io.save(tmp_path / f"r{suffix}", rec)), rec)


def test_round_trip_of_one_channel_mat(tmp_path):
    for batch in (1, 2):
        rec = recording(batch=batch, channels=1, m=100)
        assert_same(io.load(io.save(tmp_path / f"one{batch}.mat", rec)), rec)


@pytest.mark.parametrize("suffix", [".rsp", ".drv", ".tim", ".rpc"])
@pytest.mark.parametrize("m", [1024, 1500])
def test_rpc3_round_trip(tmp_path, suffix, m):
    rec = recording(m=m)
    back = io.load(io.save(tmp_path / f"r{suffix}", rec))
    # int16 with a per-channel scale: within half a count of max|x| / 32752.
    half_count = float(rec.data.abs().max()) / rpc3_format.INT_FULL_SCALE / 2
    assert_same(back, rec, atol=half_count * (1 + 1e-9))
    back = io.load(io.save(tmp_path / f"f{suffix}", rec, datatype="float"))
    assert_same(back, rec.with_data(rec.data.float().double()))


# -- files written by the rpc3-file package ---------------------------------------------------


@pytest.mark.parametrize("datatype", [int, float])
@pytest.mark.parametrize("pts", [256, 2048])
def test_reads_files_of_the_rpc3_package(tmp_path, datatype, pts):
    rpc3 = pytest.importorskip("rpc3.rpc3")
    rpc3.progressbar = False
    rec = recording(m=1000)
    channels = [
        rpc3.Channel(name, unit, 1 / rec.fs, rec.data[0, i].numpy())
        for i, (name, unit) in enumerate(zip(rec.channels, rec.units))
    ]
    path = tmp_path / "pkg.rsp"
    rpc3.write(str(path), channels, datatype=datatype, pts_per_group=pts)
    back = io.load(path)
    ref, _ = rpc3.read(str(path))  # the package's own reading of its file
    expected = torch.from_numpy(np.stack([c.data for c in ref]).astype(np.float64))[None]
    assert back.channels == rec.channels and back.units == rec.units
    assert back.fs == pytest.approx(rec.fs, rel=1e-12)
    torch.testing.assert_close(back.data, expected, rtol=1e-6, atol=1e-7)  # theirs: float32
    # Against the original samples: half an int16 count of the package's scale, or float32.
    bound = float(rec.data.abs().max()) / (2**15 - 16) / 2 if datatype is int else 1e-6
    assert float((back.data - rec.data).abs().max()) <= bound * (1 + 1e-9)
    # And the package reads ours.
    io.save(tmp_path / "ours.rsp", rec)
    theirs, _ = rpc3.read(str(tmp_path / "ours.rsp"))
    mine = io.load(tmp_path / "ours.rsp")
    for i, ch in enumerate(theirs):
        assert ch.name == rec.channels[i]
        # The package holds what it reads in float32.
        np.testing.assert_allclose(ch.data, mine.data[0, i].numpy(), rtol=1e-6, atol=1e-7)


# -- MATLAB v7.3 ----------------------------------------------------------------------------


def write_v73(path, data: np.ndarray, fs: float, names: list[str]) -> None:
    """A v7.3 MAT-file as MATLAB lays it out: HDF5 behind a 512-byte header, arrays
    column-major (so transposed here), cell arrays of char as object references."""
    h5py = pytest.importorskip("h5py")
    with h5py.File(path, "w", userblock_size=512) as f:
        f.create_dataset("data", data=data.T).attrs["MATLAB_class"] = np.bytes_("double")
        f.create_dataset("fs", data=np.array([[fs]])).attrs["MATLAB_class"] = np.bytes_("double")
        refs = f.create_group("#refs#")
        cells = []
        for i, name in enumerate(names):
            d = refs.create_dataset(f"c{i}", data=np.array([[ord(c)] for c in name], "u2"))
            d.attrs["MATLAB_class"] = np.bytes_("char")
            cells.append(d.ref)
        cell = f.create_dataset("channels", data=np.array([cells]), dtype=h5py.ref_dtype)
        cell.attrs["MATLAB_class"] = np.bytes_("cell")
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2026 HDF5"
    with open(path, "r+b") as f:
        f.write(header.ljust(116, b" ") + b"\0" * 8 + b"\x00\x02" + b"IM")


def test_reads_matlab_v73(tmp_path):
    data = np.random.default_rng(0).standard_normal((2, 3, 40))
    write_v73(tmp_path / "v73.mat", data, 200.0, ["x", "y", "z"])
    back = io.load(tmp_path / "v73.mat")
    assert back.fs == 200.0 and back.channels == ("x", "y", "z")
    np.testing.assert_array_equal(back.data.numpy(), data)


# -- bad files ------------------------------------------------------------------------------


def write_csv(tmp_path, text: str):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text,match",
    [
        ("time,a,a\n0,1,2\n0.01,1,2\n", "repeated: a"),
        ("time,a,\n0,1,2\n0.01,1,2\n", "must not be empty"),
        ("time,a,b\n0,1,x\n0.01,1,2\n", "row 2, column 3 is not a number: 'x'"),
        ("time,a,b\n0,1,nan\n0.01,1,2\n", "NaN or Inf at recording 0, channel 1, sample 0"),
        ("time,a,b\n0,1,2\n0.01,1\n", "row 3 has 2 cells but the header names 3"),
        ("time,a,b\n0,1,2\n0.01,1,2\n0.03,1,2\n", "not uniformly increasing"),
        ("# fs: 50\ntime,a,b\n0,1,2\n0.01,1,2\n", "inconsistent sampling rates"),
        ("a,b\n1,2\n1,2\n", "no sampling rate"),
        ("time,a,b\n", "no data rows"),
        ("# only a comment\n", "no header row"),
    ],
)
def test_bad_csv_files(tmp_path, text, match):
    with pytest.raises(FileFormatError, match=match):
        io.load(write_csv(tmp_path, text))


def test_csv_rate_from_the_caller_or_a_header(tmp_path):
    rec = io.load(write_csv(tmp_path, "a,b\n1,2\n3,4\n"), fs=20.0)
    assert rec.fs == 20.0 and rec.data.shape == (1, 2, 2)
    rec = io.load(write_csv(tmp_path, "# fs: 20\n# units: m, N\na,b\n1,2\n3,4\n"))
    assert rec.fs == 20.0 and rec.units == ("m", "N")
    with pytest.raises(FileFormatError, match="fs= 10 Hz, # fs 20 Hz"):
        io.load(write_csv(tmp_path, "# fs: 20\na,b\n1,2\n3,4\n"), fs=10.0)
    with pytest.raises(ValueError, match="holds one recording"):
        io.save(tmp_path / "two.csv", recording(batch=2))


def test_bad_binary_files(tmp_path):
    rec = recording(m=300)
    np.savez(tmp_path / "no_fs.npz", data=rec.data.numpy(), channels=np.array(rec.channels))
    with pytest.raises(FileFormatError, match="missing array\\(s\\) fs"):
        io.load(tmp_path / "no_fs.npz")
    np.savez(tmp_path / "short.npz", data=rec.data.numpy(), fs=1.0, channels=np.array(["a"]))
    with pytest.raises(FileFormatError, match="3 channel\\(s\\) but 1 name"):
        io.load(tmp_path / "short.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(FileFormatError, match="not a readable"):
        io.load(tmp_path / "junk.npz")
    path = io.save(tmp_path / "cut.rsp", rec)
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(FileFormatError, match="fewer than the header's"):
        io.load(path)
    (tmp_path / "text.rsp").write_bytes(b"hello" * 200)
    with pytest.raises(FileFormatError, match="not an RPC III file"):
        io.load(tmp_path / "text.rsp")
    (tmp_path / "x.h5").write_bytes(b"nope")
    with pytest.raises(FileFormatError, match="not a readable HDF5"):
        io.load(tmp_path / "x.h5")
    with pytest.raises(ValueError, match="unknown file suffix '.wav'"):
        io.load(tmp_path / "x.wav")
    with pytest.raises(FileNotFoundError):
        io.load(tmp_path / "missing.csv")


def test_save_never_overwrites_unless_asked(tmp_path):
    rec = recording(m=100)
    path = io.save(tmp_path / "r.npz", rec)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        io.save(path, rec)
    io.save(path, rec.with_data(rec.data * 2), overwrite=True)
    assert_same(io.load(path), rec.with_data(rec.data * 2))
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]  # no temporary files left


def test_bad_tdms_files(tmp_path):
    nptdms = pytest.importorskip("nptdms")
    path = tmp_path / "bad.tdms"
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment(
            [
                nptdms.ChannelObject("g", "a", np.zeros(10), properties={"wf_increment": 0.01}),
                nptdms.ChannelObject("g", "b", np.zeros(12), properties={"wf_increment": 0.01}),
            ]
        )
    with pytest.raises(FileFormatError, match="differ in rate .* or length \\[10, 12\\]"):
        io.load(path)
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([nptdms.ChannelObject("g", "a", np.zeros(10))])
    with pytest.raises(FileFormatError, match="no wf_increment and no fs"):
        io.load(path)
    with pytest.raises(FileFormatError, match="no group 'h'; groups: g"):
        io.load(path, group="h")
