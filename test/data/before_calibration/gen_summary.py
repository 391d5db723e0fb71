"""Final bounds-pipeline summary of the test feed (1000 Galileo samples), as JSON: level, name, message, values."""
import json, sys
import warnings
warnings.simplefilter("ignore")
from pathlib import Path
import test_bounds_pipeline as T
from gmss_ros.io.models import load_model_set
from types import SimpleNamespace
from gmss_ros.dynamics import couple

ms = load_model_set(T.REPO / "config" / "galileo.yaml")
times, force, _ = ms.event
lv, sc = ms.launch_vehicle, ms.spacecraft
i0, n = 2000, 1000
g = SimpleNamespace(sc=sc, lv=lv, t=times[i0:i0 + n] - times[i0], F=force[i0:i0 + n] @ lv.phi_force,
                    dt=float(times[1] - times[0]), system=couple(lv, sc))
over = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
f = T.Feed(g, publishers={"/sc/interface_force": 1, "/sc/member_load": 1}, **over)
f.event_info(); f.play(0, 1000); f.done()
(final,) = f.finals()
out = [{"level": s.level, "name": s.name, "message": s.message, "hardware_id": s.hardware_id,
        "values": {k: (repr(v) if isinstance(v, float) else v) for k, v in s.values.items()}} for s in final.statuses]
Path(sys.argv[1]).write_text(json.dumps(out, indent=1) + "\n")
f.pipe.close()
