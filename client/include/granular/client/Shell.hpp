#pragma once
/// What granctl derives from its own command line: "did you mean" suggestions, the shell
/// completion scripts and the manual page. All are generated from the CLI11 definitions, so
/// they never drift from the verbs and flags granctl really has.

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace granular::client {

/// The names of the verbs defined under `app` (not just the parsed ones), in their order.
std::vector<std::string> subcommandNames(const CLI::App& app);

/// The long flag names ("--out") of `app` and of the global options of `root`.
std::vector<std::string> optionNames(const CLI::App& app, const CLI::App& root);

/// Levenshtein distance between two words (insertions, deletions, substitutions).
std::size_t editDistance(const std::string& a, const std::string& b);

/// The candidate nearest to `word` if it is near enough to be a typo of it (distance at most
/// 2, or `word` a prefix of exactly one candidate); else "".
std::string closestName(const std::string& word, const std::vector<std::string>& candidates);

/// "a, b, c".
std::string joinNames(const std::vector<std::string>& names);

/// A completion script for `shell` ("bash" or "zsh") of the program `app` describes.
std::string completionScript(const CLI::App& app, const std::string& shell);

/// The manual page (roff, man(7) macros) of `app`: its description, every verb with its
/// arguments and flags, the footers (exit codes, examples).
std::string manPage(const CLI::App& app, const std::string& version);

}  // namespace granular::client
