// Starts `fsac lsp` for .fsa files (the server speaks LSP over stdio).
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("fsac").get("server.path", "fsac");
  const server = { command, args: ["lsp"] };
  client = new LanguageClient(
    "fsac",
    "fsac",
    { run: server, debug: server },
    { documentSelector: [{ scheme: "file", language: "fsa" }] }
  );
  context.subscriptions.push({ dispose: () => client && client.stop() });
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
