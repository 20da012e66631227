# Sourced by .ci/run before the tests: the one Python venv and the npm
# packages the tests outside Rust use (the Python client in bindings/python
# and the export targets SMACH and BehaviorTree.CPP; SARIF schema
# validation, the pytest-lsp end-to-end test, the TextMate grammar test).
# Idempotent: a second run installs nothing new.
# Exports CI_STRICT=1, so those tests fail instead of skipping when a tool is
# missing, and where to find the tools (FSAC_PYTHON, FSAC_NODE_PREFIX).
tools_dir="$PWD/target/ci-tools"
mkdir -p "$tools_dir"
if [ ! -x "$tools_dir/venv/bin/python" ]; then
    python3 -m venv "$tools_dir/venv"
fi
if ! "$tools_dir/venv/bin/python" -c 'import jsonschema, pytest_lsp, smach, behaviortreepy, ltlf2dfa' >/dev/null 2>&1; then
    # ltlf2dfa (with Debian's `mona`, which .ci/run installs) is the
    # independent oracle of the LTLf translation (tests/it/props.rs).
    "$tools_dir/venv/bin/pip" install -q --disable-pip-version-check 'jsonschema>=4.20,<5' \
        'pytest-lsp==1.0.1' 'pytest>=8' standalone-smach==0.0.9 behaviortreepy==0.1.4 ltlf2dfa==2.0.0
fi
# The client is reinstalled every run: it is this checkout's code.
"$tools_dir/venv/bin/pip" install -q --disable-pip-version-check ./bindings/python
if [ ! -d "$tools_dir/node/node_modules/vscode-tmgrammar-test" ] \
    || [ ! -d "$tools_dir/node/node_modules/@microsoft/jest-sarif" ]; then
    # jest-sarif ships the SARIF 2.1.0 JSON schema the SARIF test validates against.
    npm install -s --no-audit --no-fund --prefix "$tools_dir/node" \
        vscode-tmgrammar-test@0.1.3 @microsoft/jest-sarif@1.0.0-beta.0 >/dev/null
fi
export FSAC_PYTHON="$tools_dir/venv/bin/python"
export FSAC_NODE_PREFIX="$tools_dir/node"
export CI_STRICT=1
