# Sourced by .ci/run after `cargo test` (which built target/release/fsac):
# the tools' tests that run outside cargo, in the environment .ci/tools-env.sh
# made. pytest's exit status 5 (no test collected) is a failure here: the
# end-to-end test must run.
FSAC_BIN="$PWD/target/release/fsac" "$FSAC_PYTHON" -m pytest -q -p no:cacheprovider -c tests/python/pytest.ini tests/python
(cd editors/vscode && "$FSAC_NODE_PREFIX/node_modules/.bin/vscode-tmgrammar-test" -g syntaxes/fsa.tmLanguage.json 'tests/*.fsa')
