"""Every app and server the tests start keeps its job store in a temporary directory of its test
process (not the user's ``~/.local/share/grasp-planner``); a test that needs its own passes
``data_dir`` or sets GRASP_PLANNER_DATA_DIR. The hosts served include the TestClient's."""

import os
import tempfile

if "GRASP_PLANNER_DATA_DIR" not in os.environ or os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["GRASP_PLANNER_DATA_DIR"] = tempfile.mkdtemp(prefix="grasp-planner-test-data-")

# Starlette's TestClient sends "Host: testserver"; the servers the tests start are reached as
# 127.0.0.1 (in the default list). A test of the host rule passes allowed_hosts itself.
os.environ.setdefault("GRASP_PLANNER_ALLOWED_HOSTS", "localhost,127.0.0.1,testserver")
