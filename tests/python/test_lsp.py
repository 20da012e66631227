"""End to end: `fsac lsp` driven by a real LSP client (pytest-lsp / pygls).

Run by `.ci/run` in the venv `.ci/tools-env.sh` makes; `FSAC_BIN` names the
binary (default: target/release/fsac). The checks are what an editor user
sees: diagnostics on open and change, a hover, a definition into another
file, symbols, completion and formatting, then a clean shutdown.
"""

import os
import pathlib
import shutil

import pytest
import pytest_lsp
from lsprotocol import types
from pytest_lsp import ClientServerConfig, LanguageClient

ROOT = pathlib.Path(__file__).resolve().parents[2]
FSAC = os.environ.get("FSAC_BIN", str(ROOT / "target" / "release" / "fsac"))


@pytest_lsp.fixture(config=ClientServerConfig(server_command=[FSAC, "lsp"]))
async def client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(
        types.InitializeParams(capabilities=types.ClientCapabilities())
    )
    yield
    await lsp_client.shutdown_session()


@pytest.fixture
def examples(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    return tmp_path / "examples"


def open_doc(client, path, text):
    uri = path.as_uri()
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(
                uri=uri, language_id="fsa", version=1, text=text
            )
        )
    )
    return uri


def position(text, needle, shift=0):
    i = text.index(needle) + shift
    line = text.count("\n", 0, i)
    return types.Position(line=line, character=i - (text.rfind("\n", 0, i) + 1))


async def test_diagnostics_on_open_and_change(client: LanguageClient, tmp_path):
    path = tmp_path / "a.fsa"
    path.write_text("const X: real = 1\n")
    uri = open_doc(client, path, "const X: real = nope\n")
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    diags = client.diagnostics[uri]
    assert [d.code for d in diags] == ["E0101"]
    assert diags[0].range.start == types.Position(line=0, character=16)
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[types.TextDocumentContentChangeWholeDocument(text="const X: real = 2\n")],
        )
    )
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    assert list(client.diagnostics[uri]) == []


async def test_features_on_the_explorer(client: LanguageClient, examples):
    path = examples / "explorer.fsa"
    text = path.read_text()
    uri = open_doc(client, path, text)
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    assert list(client.diagnostics[uri]) == []
    doc = types.TextDocumentIdentifier(uri=uri)

    hover = await client.text_document_hover_async(
        types.HoverParams(text_document=doc, position=position(text, "= RobotMove", 3))
    )
    assert "skill RobotMove -> success | failure" in hover.contents.value

    where = await client.text_document_definition_async(
        types.DefinitionParams(text_document=doc, position=position(text, "= RobotMove", 3))
    )
    assert where.uri == (examples / "pr2" / "skills.fsa").as_uri()

    symbols = await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=doc)
    )
    explorer = next(s for s in symbols if s.name == "Explorer")
    assert len(explorer.children) == text.count("\n    state ")

    line = position(text, "        failure -> NeuralNetwork_51")
    items = await client.text_document_completion_async(
        types.CompletionParams(text_document=doc, position=types.Position(line=line.line, character=9))
    )
    assert [i.label for i in items] == ["success", "failure"]

    edits = await client.text_document_formatting_async(
        types.DocumentFormattingParams(
            text_document=doc, options=types.FormattingOptions(tab_size=4, insert_spaces=True)
        )
    )
    assert not edits


async def test_module_from_the_project_root(client: LanguageClient, tmp_path):
    # Issue 23, item 8: a file in a subfolder of an `fsa.toml` project
    # resolves modules from the project root, as `fsac check` does.
    (tmp_path / "fsa.toml").write_text("")
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "common.fsa").write_text("const K: real = 1\n")
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "a.fsa"
    text = "use lib.common.K\nconst A: real = K\n"
    path.write_text(text)
    uri = open_doc(client, path, text)
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    assert list(client.diagnostics[uri]) == []


async def test_evolve_item_keys_complete(client: LanguageClient, examples):
    # Issue 23, item 20: `world`, `skills` and `reward` are offered in an evolve item.
    path = examples / "explore.fsa"
    text = path.read_text()
    uri = open_doc(client, path, text)
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    items = await client.text_document_completion_async(
        types.CompletionParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            position=position(text, "    population: 200", 6),
        )
    )
    labels = [i.label for i in items]
    assert {"world", "skills", "reward", "population"} <= set(labels), labels
