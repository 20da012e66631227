# Sourced by .ci/run after `cargo test` (which built target/release/fsac):
# the tools' tests that run outside cargo, in the environment .ci/tools-env.sh
# made. pytest exits 5 when it collected no test; here that is a failure,
# since the end-to-end test must run.
pytest_status=0
FSAC_BIN="$PWD/target/release/fsac" "$FSAC_PYTHON" -m pytest -q -p no:cacheprovider \
    -c tests/python/pytest.ini tests/python || pytest_status=$?
if [ "$pytest_status" -eq 5 ]; then
    echo "tests/python: pytest collected no test"
fi
[ "$pytest_status" -eq 0 ]
(cd editors/vscode && "$FSAC_NODE_PREFIX/node_modules/.bin/vscode-tmgrammar-test" -g syntaxes/fsa.tmLanguage.json 'tests/*.fsa')
