#include "granular/client/Shell.hpp"

#include <algorithm>
#include <functional>
#include <sstream>

namespace granular::client {

namespace {

std::vector<const CLI::App*> verbsOf(const CLI::App& app) {
  return app.get_subcommands([](const CLI::App*) { return true; });
}

std::vector<const CLI::Option*> optionsOf(const CLI::App& app) {
  return app.get_options([](const CLI::Option*) { return true; });
}

/// "-O, --out FILE" / "--force" / "ID".
std::string optionLabel(const CLI::Option& option) {
  if (!option.nonpositional()) return option.get_name();
  std::string label;
  for (const auto& s : option.get_snames()) label += (label.empty() ? "-" : ", -") + s;
  for (const auto& l : option.get_lnames()) label += (label.empty() ? "--" : ", --") + l;
  if (option.get_items_expected_max() > 0) {
    std::string type = option.get_type_name();
    if (type.empty() || type.find(' ') != std::string::npos || type.find(':') != std::string::npos)
      type = "VALUE";
    label += " " + type;
  }
  return label;
}

/// Escapes text for roff: backslashes, and a leading '.' or '\''.
std::string roff(const std::string& text) {
  std::string out;
  for (const char ch : text) {
    if (ch == '\\') {
      out += "\\e";
    } else if (ch == '-') {
      out += "\\-";
    } else {
      out += ch;
    }
  }
  std::string fixed;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    if (!line.empty() && (line.front() == '.' || line.front() == '\'')) line = "\\&" + line;
    fixed += line + "\n";
  }
  return fixed;
}

/// The words a completion offers after `app`: its verbs and its long and short flags.
std::string completionWords(const CLI::App& app) {
  std::string words;
  for (const auto* sub : verbsOf(app)) words += (words.empty() ? "" : " ") + sub->get_name();
  for (const auto* o : optionsOf(app)) {
    if (!o->nonpositional()) continue;
    for (const auto& l : o->get_lnames()) words += (words.empty() ? "--" : " --") + l;
    for (const auto& sn : o->get_snames()) words += (words.empty() ? "-" : " -") + sn;
  }
  return words;
}

void collectEntries(const CLI::App& app, const std::string& path,
                    std::vector<std::pair<std::string, std::string>>& out) {
  out.emplace_back(path, completionWords(app));
  for (const auto* sub : verbsOf(app)) {
    collectEntries(*sub, path + " " + sub->get_name(), out);
  }
}

void manSection(const CLI::App& app, const std::string& path, std::string& out) {
  if (!path.empty()) {
    std::string synopsis = path;
    for (const auto* o : optionsOf(app)) {
      if (!o->nonpositional())
        synopsis += o->get_required() ? " " + o->get_name() : " [" + o->get_name() + "]";
    }
    if (!verbsOf(app).empty()) synopsis += " VERB";
    out += ".SS \"" + roff(synopsis).substr(0, roff(synopsis).size() - 1) + "\"\n";
    out += roff(app.get_description());
    for (const auto* o : optionsOf(app)) {
      if (o->get_lnames().size() == 1 && o->get_lnames().front() == "help") continue;
      out += ".TP\n\\fB" + roff(optionLabel(*o)).substr(0, roff(optionLabel(*o)).size() - 1) +
             "\\fR\n" + roff(o->get_description().empty() ? "(argument)" : o->get_description());
    }
    const std::string footer = app.get_footer();
    if (!footer.empty()) {
      out += ".PP\n.nf\n" + roff(footer.front() == '\n' ? footer.substr(1) : footer) + ".fi\n";
    }
  }
  for (const auto* sub : verbsOf(app)) {
    manSection(*sub, path.empty() ? "granctl " + sub->get_name() : path + " " + sub->get_name(),
               out);
  }
}

}  // namespace

std::vector<std::string> subcommandNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const auto* sub : verbsOf(app)) names.push_back(sub->get_name());
  return names;
}

std::vector<std::string> optionNames(const CLI::App& app, const CLI::App& root) {
  std::vector<std::string> names;
  for (const CLI::App* a : {&app, &root}) {
    for (const auto* o : optionsOf(*a)) {
      for (const auto& l : o->get_lnames()) names.push_back("--" + l);
    }
    if (&app == &root) break;
  }
  return names;
}

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string closestName(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t bestDistance = 3;  // a typo is at most two edits away
  std::vector<std::string> extensions;
  for (const auto& c : candidates) {
    if (c.size() > word.size() && c.compare(0, word.size(), word) == 0) extensions.push_back(c);
    const std::size_t d = editDistance(word, c);
    if (d < bestDistance) {
      bestDistance = d;
      best = c;
    }
  }
  if (!best.empty()) return best;
  return extensions.size() == 1 ? extensions.front() : std::string();
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string text;
  for (const auto& n : names) text += (text.empty() ? "" : ", ") + n;
  return text;
}

std::string completionScript(const CLI::App& app, const std::string& shell) {
  std::vector<std::pair<std::string, std::string>> entries;
  collectEntries(app, "granctl", entries);
  std::string script;
  if (shell == "zsh") {
    script +=
        "#compdef granctl\n# zsh completion of granctl (granctl completion zsh)\n"
        "autoload -U +X bashcompinit && bashcompinit\n";
  } else {
    script += "# bash completion of granctl (granctl completion bash)\n";
  }
  std::string global;
  for (const auto* o : optionsOf(app)) {
    for (const auto& l : o->get_lnames()) global += (global.empty() ? "--" : " --") + l;
    for (const auto& sn : o->get_snames()) global += (global.empty() ? "-" : " -") + sn;
  }
  script += "_granctl() {\n  local global=\"" + global + "\"\n  local -A words=(\n";
  for (const auto& [path, words] : entries) {
    script += "    [\"" + path + "\"]=\"" + words + "\"\n";
  }
  script +=
      "  )\n"
      "  local cur=\"${COMP_WORDS[COMP_CWORD]}\" key=granctl w next\n"
      "  for w in \"${COMP_WORDS[@]:1:COMP_CWORD-1}\"; do\n"
      "    next=\"$key $w\"\n"
      "    [[ -n \"${words[$next]+set}\" ]] && key=\"$next\"\n"
      "  done\n"
      "  local offer=\"${words[$key]}\"\n"
      "  [[ \"$key\" != granctl ]] && offer+=\" $global\"\n"
      "  COMPREPLY=($(compgen -W \"$offer\" -- \"$cur\"))\n"
      "  if [[ ${#COMPREPLY[@]} -eq 0 && \"$cur\" != -* ]]; then\n"
      "    COMPREPLY=($(compgen -f -- \"$cur\"))\n"
      "  fi\n"
      "}\n"
      "complete -o filenames -F _granctl granctl\n";
  return script;
}

std::string manPage(const CLI::App& app, const std::string& version) {
  std::string out;
  out += ".TH GRANCTL 1 \"\" \"granctl " + version + "\" \"granular\"\n";
  out += ".SH NAME\ngranctl \\- " + roff("the command-line client of granulard");
  out += ".SH SYNOPSIS\n.B granctl\n[\\fIGLOBAL OPTIONS\\fR] \\fIVERB\\fR [\\fIARGS\\fR]\n";
  out += ".SH DESCRIPTION\n" + roff(app.get_description());
  out += ".SH GLOBAL OPTIONS\n";
  for (const auto* o : optionsOf(app)) {
    out += ".TP\n\\fB" + roff(optionLabel(*o)).substr(0, roff(optionLabel(*o)).size() - 1) +
           "\\fR\n" + roff(o->get_description());
  }
  out += ".SH VERBS\n";
  manSection(app, "", out);
  const std::string footer = app.get_footer();
  out += ".SH NOTES\n.nf\n" + roff(footer.front() == '\n' ? footer.substr(1) : footer) + ".fi\n";
  out += ".SH ENVIRONMENT\n.TP\n.B GRANCTL_SERVER\n" + roff("granulard's URL (--server wins)") +
         ".TP\n.B GRANCTL_TOKEN\n" + roff("the bearer token (--token-file wins)") +
         ".TP\n.B GRANULAR_DATA_DIR\n" +
         roff(
             "granulard's data directory, whose token file DATA/token is read when neither "
             "--token-file nor GRANCTL_TOKEN is given (--data-dir wins; default granular-data)");
  out += ".SH FILES\n.TP\n.I DATA/token\n" +
         roff("the bearer token granulard creates on its first start (mode 0600)");
  out += ".SH SEE ALSO\n.BR granulard (1)\n";
  return out;
}

}  // namespace granular::client
