import os

import contract

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def pytest_sessionfinish(session, exitstatus):
    if contract.STATS:
        contract.dump(os.path.join(ROOT, "build", "bench", "reliability_property_cases.json"))
