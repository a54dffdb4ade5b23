"""Property-based fuzzing of the whole API from its OpenAPI schema (schemathesis).

Every generated request must get an answer below 500 that conforms to the
schema.  The last test checks that at least 500 requests were generated.
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from helidyn_app import Settings, create_app

APP = create_app(Settings(time_limit_s=60.0))
SCHEMA = schemathesis.openapi.from_asgi("/openapi.json", APP)
SENT: list[int] = []
EXAMPLES_PER_OPERATION = 45


@SCHEMA.parametrize()
@settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms(case: schemathesis.Case) -> None:
    response = case.call()
    SENT.append(response.status_code)
    assert response.status_code < 500, (case.method, case.path, case.body, response.text[:500])
    # The schema gives types and shapes; physical validity (a gear that is not meshed may not take a
    # torque, k(t) >= 0, ...) is the library's, so schema-valid data may rightly get a 422.  Every
    # other check stays: status codes, headers, content types, answers matching their schemas.
    case.validate_response(response, excluded_checks=[positive_data_acceptance])


def test_enough_requests_were_generated() -> None:
    assert len(SENT) >= 500, len(SENT)
    assert any(code == 200 for code in SENT) and any(code == 422 for code in SENT)
