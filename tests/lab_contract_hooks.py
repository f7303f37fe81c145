"""schemathesis hooks of ``tests/test_lab_contract.py`` (loaded with ``SCHEMATHESIS_HOOKS``).

One check beside schemathesis' own: a schema-valid request (positive mode) that the lab
refuses with 422 must be refused by the loader's own checks -- a value's magnitude, a rule
across keys, a run-size bound, all answered with the CLI's message -- never by the API's
request validation (whose messages are pydantic's: the schema promised the request was well
formed, so such a refusal means the description and the server disagree).
"""
import schemathesis

#: words of pydantic's messages (the API's request validation), never in the loader's
SCHEMA_WORDS = ("Input should", "String should", "Field required", "Extra inputs are not permitted",
                "List should", "Value error", "validation error", "Unable to extract tag")


@schemathesis.check
def refused_only_by_the_loader(ctx, response, case):
    meta = getattr(case, "meta", None)
    mode = getattr(getattr(meta, "generation", None), "mode", None)
    if mode is not None and mode.is_positive and response.status_code == 422:
        try:
            msg = response.json().get("error", "")
        except ValueError:
            msg = response.text
        hit = [w for w in SCHEMA_WORDS if w in msg]
        if hit:
            raise AssertionError(f"a schema-valid request refused by the API's own validation: {msg}")
    return None
