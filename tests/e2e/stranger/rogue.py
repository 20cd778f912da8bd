"""rogue.py D SECONDS: a process of the run's user that the run did not start, answering every
sensor sample of domain D with its own torque [3, -3] N*m for SECONDS (busy-polling)."""
import ctypes
import importlib.util
import os
import sys
import time

spec = importlib.util.spec_from_file_location(
    "sd", os.path.join(os.path.dirname(os.path.abspath(__file__)), "stranger_drive.py"))
sd = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sd)
import iceoryx2 as iox  # noqa: E402

D, secs = sys.argv[1], float(sys.argv[2])
cfg = iox.config.default(); cfg.global_cfg.prefix = iox.FileName.new(f"flexhil_{D}_")
node = iox.NodeBuilder.new().config(cfg).create(iox.ServiceType.Ipc)
def ps(name, t):
    return (node.service_builder(iox.ServiceName.new(name)).publish_subscribe(t)
            .subscriber_max_buffer_size(1024).history_size(0).max_subscribers(8)
            .max_publishers(8).max_nodes(16).enable_safe_overflow(True).open_or_create())
sub = ps("flexhil/sensor", sd.SensorSample).subscriber_builder().buffer_size(16).create()
pub = ps("flexhil/command", sd.TorqueCommand).publisher_builder().max_loaned_samples(2).create()
end = time.monotonic() + secs; n = 0
while time.monotonic() < end:
    s = sub.receive()
    if s is None:
        continue
    seq = s.payload().contents.seq; s.delete()
    t = sd.now_ns()
    pub.send_copy(sd.TorqueCommand(3, 0, n, seq, t, t, (ctypes.c_double * 2)(3.0, -3.0))); n += 1
print("rogue sent", n)
