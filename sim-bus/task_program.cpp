// Task-program lexer, recursive-descent parser and checks (docs/task-language.md).
#include "sim/task_program.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>

namespace tcss::sim {

namespace {

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

bool iequals(std::string_view a, std::string_view b) {
  return lower(a) == lower(b);
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::string x = lower(a), y = lower(b);
  std::vector<std::size_t> row(y.size() + 1);
  for (std::size_t j = 0; j <= y.size(); ++j)
    row[j] = j;
  for (std::size_t i = 1; i <= x.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= y.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (x[i - 1] == y[j - 1] ? 0u : 1u)});
      diag = up;
    }
  }
  return row[y.size()];
}

/// "; did you mean X?" when one candidate is close enough, else "".
std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = 0;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (best.empty() || d < best_d) {
      best = c;
      best_d = d;
    }
  }
  const std::size_t limit = std::max<std::size_t>(1, std::min<std::size_t>(3, word.size() / 3));
  if (best.empty() || best_d > limit) return "";
  return "; did you mean " + best + "?";
}

// ---------------------------------------------------------------------------------------------
// Lexer

enum class Tok : std::uint8_t {
  kIdent,
  kNumber,
  kString,
  kAssign,  // :=
  kSemi,
  kComma,
  kLBracket,
  kRBracket,
  kLParen,
  kRParen,
  kLBrace,
  kRBrace,
  kBackslash,
  kMinus,
  kPlus,
  kEof,
};

struct Token {
  Tok kind = Tok::kEof;
  std::string text;  // identifier / string contents / number spelling / punctuation
  double number = 0.0;
  SourceLoc loc{};
  SourceLoc end{};  // just after the token
};

std::string describe(const Token& t) {
  switch (t.kind) {
    case Tok::kEof:
      return "the end of the file";
    case Tok::kString:
      return "the string \"" + t.text + "\"";
    case Tok::kNumber:
      return "the number " + t.text;
    case Tok::kIdent:
      return "'" + t.text + "'";
    default:
      return "'" + t.text + "'";
  }
}

class Lexer {
 public:
  Lexer(std::string_view src, const std::string& file) : src_(src), file_(file) {}

  std::vector<Token> run() {
    std::vector<Token> out;
    for (;;) {
      skip_space_and_comments();
      Token t;
      t.loc = {line_, col_};
      if (pos_ >= src_.size()) {
        t.kind = Tok::kEof;
        t.end = t.loc;
        out.push_back(t);
        return out;
      }
      const char c = src_[pos_];
      if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
        while (pos_ < src_.size() &&
               (std::isalnum(static_cast<unsigned char>(src_[pos_])) || src_[pos_] == '_'))
          t.text += advance();
        t.kind = Tok::kIdent;
      } else if (std::isdigit(static_cast<unsigned char>(c))) {
        lex_number(t);
      } else if (c == '"') {
        lex_string(t);
      } else if (c == ':' && peek(1) == '=') {
        t.text = ":=";
        advance();
        advance();
        t.kind = Tok::kAssign;
      } else {
        static constexpr std::pair<char, Tok> kPunct[] = {
            {';', Tok::kSemi},     {',', Tok::kComma},  {'[', Tok::kLBracket},
            {']', Tok::kRBracket}, {'(', Tok::kLParen}, {')', Tok::kRParen},
            {'{', Tok::kLBrace},   {'}', Tok::kRBrace}, {'\\', Tok::kBackslash},
            {'-', Tok::kMinus},    {'+', Tok::kPlus},
        };
        bool found = false;
        for (const auto& [ch, kind] : kPunct) {
          if (ch == c) {
            t.kind = kind;
            t.text = std::string(1, advance());
            found = true;
            break;
          }
        }
        if (!found) {
          if (c == '=')
            fail(t.loc,
                 "unexpected '=': assignment is written ':=' (for example constType := "
                 "\"222111\";)");
          if (c == ':') fail(t.loc, "unexpected ':': did you mean ':='?");
          std::string shown = std::isprint(static_cast<unsigned char>(c))
                                  ? std::string("'") + c + "'"
                                  : "byte " + std::to_string(static_cast<unsigned char>(c));
          fail(t.loc, "unexpected character " + shown +
                          "; comments start with '!' and run to the end of the line");
        }
      }
      t.end = {line_, col_};
      out.push_back(std::move(t));
    }
  }

 private:
  [[noreturn]] void fail(SourceLoc loc, const std::string& msg) const {
    throw TaskProgramError(file_, loc, msg);
  }
  [[nodiscard]] char peek(std::size_t k) const {
    return pos_ + k < src_.size() ? src_[pos_ + k] : '\0';
  }
  char advance() {
    const char c = src_[pos_++];
    if (c == '\n') {
      ++line_;
      col_ = 1;
    } else {
      ++col_;
    }
    return c;
  }
  void skip_space_and_comments() {
    while (pos_ < src_.size()) {
      const char c = src_[pos_];
      if (c == '!') {
        while (pos_ < src_.size() && src_[pos_] != '\n')
          advance();
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        advance();
      } else {
        break;
      }
    }
  }
  void lex_number(Token& t) {
    auto digits = [&] {
      while (pos_ < src_.size() && std::isdigit(static_cast<unsigned char>(src_[pos_])))
        t.text += advance();
    };
    digits();
    if (peek(0) == '.') {
      t.text += advance();
      if (!std::isdigit(static_cast<unsigned char>(peek(0))))
        fail(t.loc, "malformed number '" + t.text + "': write digits after the decimal point");
      digits();
    }
    if (peek(0) == 'e' || peek(0) == 'E') {
      t.text += advance();
      if (peek(0) == '+' || peek(0) == '-') t.text += advance();
      if (!std::isdigit(static_cast<unsigned char>(peek(0))))
        fail(t.loc, "malformed number '" + t.text + "': the exponent needs digits");
      digits();
    }
    if (std::isalnum(static_cast<unsigned char>(peek(0))) || peek(0) == '_' || peek(0) == '.') {
      std::string bad = t.text;
      std::size_t k = 0;
      while (std::isalnum(static_cast<unsigned char>(peek(k))) || peek(k) == '_' || peek(k) == '.')
        bad += peek(k++);
      fail(t.loc, "malformed number '" + bad + "'");
    }
    t.kind = Tok::kNumber;
    t.number = std::strtod(t.text.c_str(), nullptr);
  }
  void lex_string(Token& t) {
    advance();  // opening quote
    for (;;) {
      if (pos_ >= src_.size() || src_[pos_] == '\n')
        fail(t.loc, "unterminated string: close it with '\"' on the same line");
      const char c = advance();
      if (c == '"') {
        if (peek(0) == '"') {  // RAPID writes a quote inside a string as ""
          t.text += advance();
          continue;
        }
        break;
      }
      t.text += c;
    }
    t.kind = Tok::kString;
  }

  std::string_view src_;
  const std::string& file_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int col_ = 1;
};

// ---------------------------------------------------------------------------------------------
// Parser

/// An aggregate value: a number, a string, or a bracketed list of values.
struct Value {
  enum class Kind : std::uint8_t { kNumber, kString, kList } kind = Kind::kNumber;
  double number = 0.0;
  std::string str;
  std::vector<Value> items;
  SourceLoc loc{};
};

/// A parsed instruction argument: a name, number or string, with an optional \ID:=n.
struct Arg {
  Token tok;
  bool has_id = false;
  Token id_value;
};

/// Names resolved after the whole module is read (RAPID data may be declared after use).
struct PendingRef {
  int statement = 0;
  std::string name;
  SourceLoc loc{};
  enum class Role : std::uint8_t { kTarget, kSyncIdent, kTasks } role = Role::kTarget;
};

const std::vector<std::string>& instruction_names() {
  static const std::vector<std::string> k = {
      "activateCollAvSystem",
      "deactivateCollAvSystem",
      "WaitUntil",
      "WaitTime",
      "MoveL",
      "MoveJ",
      "MoveAbsJ",
      "SyncMoveOn",
      "SyncMoveOff",
      "WaitSyncTask",
  };
  return k;
}

const std::vector<std::string>& assignable_names() {
  static const std::vector<std::string> k = {"constType",   "relType",      "robTransReq",
                                             "robTransAll", "robTaskCompl", "taskStart"};
  return k;
}

const std::vector<std::string>& flag_names() {
  static const std::vector<std::string> k = {"taskStart", "robTransReq", "robTransAll",
                                             "robTaskCompl"};
  return k;
}

bool parse_flag(std::string_view name, Flag& out) {
  static constexpr Flag kFlags[] = {Flag::kTaskStart, Flag::kRobTransReq, Flag::kRobTransAll,
                                    Flag::kRobTaskCompl};
  for (Flag f : kFlags) {
    if (iequals(name, flag_name(f))) {
      out = f;
      return true;
    }
  }
  return false;
}

/// RAPID instructions that the emulated controller's communication routine performs itself.
bool is_routine_instruction(std::string_view name) {
  static const char* const k[] = {"StopMove",  "StartMove",    "StorePath",  "RestoPath",
                                  "ClearPath", "SpeedRefresh", "MocGenInstr"};
  for (const char* n : k)
    if (iequals(name, n)) return true;
  return false;
}

std::string loc_text(SourceLoc l) {
  return "line " + std::to_string(l.line);
}

class Parser {
 public:
  Parser(std::vector<Token> toks, const std::string& file) : t_(std::move(toks)), file_(file) {
    p_.file = file;
  }

  Program run() {
    parse_module();
    resolve();
    check_protocol();
    return std::move(p_);
  }

 private:
  // ---- token helpers
  [[noreturn]] void fail(SourceLoc loc, const std::string& msg) const {
    throw TaskProgramError(file_, loc, msg);
  }
  const Token& cur() const { return t_[i_]; }
  const Token& prev() const { return t_[i_ > 0 ? i_ - 1 : 0]; }
  const Token& next_tok() const { return t_[std::min(i_ + 1, t_.size() - 1)]; }
  Token take() {
    Token t = t_[i_];
    if (i_ + 1 < t_.size()) ++i_;
    return t;
  }
  bool at_kw(std::string_view kw) const {
    return cur().kind == Tok::kIdent && iequals(cur().text, kw);
  }
  bool accept(Tok k) {
    if (cur().kind != k) return false;
    take();
    return true;
  }
  void expect_semi(std::string_view after) {
    if (cur().kind == Tok::kSemi) {
      take();
      return;
    }
    fail(prev().end, "expected ';' after " + std::string(after) + ", found " + describe(cur()));
  }
  Token expect(Tok k, const std::string& what) {
    if (cur().kind != k) fail(cur().loc, "expected " + what + ", found " + describe(cur()));
    return take();
  }
  Token expect_ident(const std::string& what) { return expect(Tok::kIdent, what); }

  // ---- module level
  void parse_module() {
    if (cur().kind == Tok::kEof)
      fail(cur().loc,
           "the program is empty: write one MODULE T_ROB_L (left arm) or "
           "T_ROB_R (right arm) ... ENDMODULE");
    if (!at_kw("MODULE"))
      fail(cur().loc, "expected MODULE at the start of the program, found " + describe(cur()) +
                          "; a program is one MODULE T_ROB_L or T_ROB_R ... ENDMODULE");
    const Token kw = take();
    const Token name = expect_ident("the module name T_ROB_L or T_ROB_R after MODULE");
    if (iequals(name.text, "T_ROB_L")) {
      p_.arm = 0;
    } else if (iequals(name.text, "T_ROB_R")) {
      p_.arm = 1;
    } else {
      fail(name.loc, "module '" + name.text +
                         "' names no arm: call it T_ROB_L (left arm) or T_ROB_R (right arm)");
    }
    p_.module = p_.arm == 0 ? "T_ROB_L" : "T_ROB_R";  // canonical spelling
    p_.module_loc = kw.loc;
    bool have_main = false;
    for (;;) {
      if (at_kw("CONST") || at_kw("VAR") || at_kw("PERS")) {
        parse_declaration();
      } else if (at_kw("PROC")) {
        const Token proc = take();
        const Token pname = expect_ident("a routine name after PROC");
        if (!iequals(pname.text, "main"))
          fail(pname.loc, "only PROC main() is supported: rename '" + pname.text +
                              "' to main or move its statements into main");
        if (have_main) fail(proc.loc, "PROC main is defined twice; keep one");
        expect(Tok::kLParen, "'(' after PROC main");
        expect(Tok::kRParen, "')': PROC main takes no parameters");
        parse_body(proc.loc);
        have_main = true;
      } else if (at_kw("ENDMODULE")) {
        const Token end = take();
        if (!have_main)
          fail(end.loc, "module " + p_.module +
                            " has no PROC main(): add PROC main() ... ENDPROC before ENDMODULE");
        break;
      } else if (cur().kind == Tok::kEof) {
        fail(cur().loc, "missing ENDMODULE: module " + p_.module + " opened at " +
                            loc_text(p_.module_loc) + " is not closed");
      } else if (cur().kind == Tok::kIdent &&
                 (is_instruction(cur().text) || next_tok().kind == Tok::kAssign)) {
        fail(cur().loc, "statements belong inside PROC main() ... ENDPROC, found " +
                            describe(cur()) + " at module level");
      } else {
        fail(cur().loc,
             "expected a declaration (CONST, VAR, PERS), PROC main() or ENDMODULE, found " +
                 describe(cur()));
      }
    }
    if (cur().kind != Tok::kEof)
      fail(cur().loc, "found " + describe(cur()) +
                          " after ENDMODULE: a file holds exactly one module (one arm)");
  }

  static bool is_instruction(std::string_view name) {
    for (const auto& n : instruction_names())
      if (iequals(n, name)) return true;
    return false;
  }

  struct DeclName {
    std::string name;
    SourceLoc loc;
  };

  void check_new_name(const Token& name) {
    for (const char* b : {"constType", "relType", "taskStart", "robTransReq", "robTransAll",
                          "robTaskCompl", "tool0", "vmax", "fine", "TRUE", "FALSE", "NOT"}) {
      if (iequals(name.text, b))
        fail(name.loc, "'" + name.text +
                           "' is built in and cannot be declared; remove this "
                           "declaration or pick another name");
    }
    for (const auto& d : declared_) {
      if (iequals(d.name, name.text))
        fail(name.loc, "'" + name.text + "' is already declared at " + loc_text(d.loc) +
                           "; give this one another name");
    }
    declared_.push_back({name.text, name.loc});
  }

  Value parse_value(int depth = 0) {
    Value v;
    v.loc = cur().loc;
    if (depth > 4) fail(v.loc, "the value is nested too deeply; targets nest two levels");
    if (accept(Tok::kLBracket)) {
      v.kind = Value::Kind::kList;
      if (cur().kind != Tok::kRBracket) {
        for (;;) {
          v.items.push_back(parse_value(depth + 1));
          if (accept(Tok::kComma)) continue;
          if (cur().kind == Tok::kRBracket) break;
          fail(cur().loc, "expected ',' or ']' in the value, found " + describe(cur()));
        }
      }
      take();
      return v;
    }
    double sign = 1.0;
    if (cur().kind == Tok::kMinus || cur().kind == Tok::kPlus) {
      sign = cur().kind == Tok::kMinus ? -1.0 : 1.0;
      take();
      if (cur().kind != Tok::kNumber)
        fail(cur().loc, "expected a number after the sign, found " + describe(cur()));
    }
    if (cur().kind == Tok::kNumber) {
      v.kind = Value::Kind::kNumber;
      v.number = sign * take().number;
      return v;
    }
    if (cur().kind == Tok::kString) {
      v.kind = Value::Kind::kString;
      v.str = take().text;
      return v;
    }
    fail(cur().loc,
         "expected a value (a number, a string or a [...] list), found " + describe(cur()));
  }

  /// Reads a list of `n` numbers; `what` names it in messages.
  template <std::size_t N>
  void numbers(const Value& v, std::array<double, N>& out, const std::string& what,
               const std::string& shape) {
    if (v.kind != Value::Kind::kList) fail(v.loc, what + " must be a list " + shape);
    if (v.items.size() != N)
      fail(v.loc, what + " needs " + std::to_string(N) + " numbers " + shape + ", found " +
                      std::to_string(v.items.size()));
    for (std::size_t k = 0; k < N; ++k) {
      if (v.items[k].kind != Value::Kind::kNumber)
        fail(v.items[k].loc, what + " holds numbers only " + shape);
      if (!std::isfinite(v.items[k].number)) fail(v.items[k].loc, what + ": number out of range");
      out[k] = v.items[k].number;
    }
  }

  void parse_declaration() {
    const Token storage = take();
    const Token type = expect_ident("a data type (robtarget, jointtarget, syncident, tasks)");
    const std::string ty = lower(type.text);
    static const std::vector<std::string> kTypes = {"robtarget", "jointtarget", "syncident",
                                                    "tasks"};
    if (std::find(kTypes.begin(), kTypes.end(), ty) == kTypes.end())
      fail(type.loc, "unknown data type '" + type.text +
                         "': the task language declares robtarget, jointtarget, syncident "
                         "and tasks" +
                         did_you_mean(type.text, kTypes));
    const Token name = expect_ident("a name after " + type.text);
    check_new_name(name);
    const std::string st = lower(storage.text);
    int dim = -1;
    SourceLoc dim_loc{};
    if (cur().kind == Tok::kLBrace) {
      dim_loc = take().loc;
      const Token n = expect(Tok::kNumber, "the number of tasks inside '{ }'");
      dim = static_cast<int>(n.number);
      if (n.number != dim || dim < 1) fail(n.loc, "the array size must be a positive integer");
      expect(Tok::kRBrace, "'}'");
      if (ty != "tasks")
        fail(dim_loc, "only tasks data is an array here; declare one " + type.text +
                          " per name without '{ }'");
    }
    if (ty == "syncident") {
      if (st != "var")
        fail(storage.loc,
             "a syncident is declared VAR (as in RAPID): VAR syncident " + name.text + ";");
      if (cur().kind == Tok::kAssign)
        fail(cur().loc, "a syncident takes no value: VAR syncident " + name.text + ";");
      expect_semi("the declaration of " + name.text);
      p_.syncidents.push_back({name.text, name.loc});
      return;
    }
    if (ty == "tasks" && st != "pers")
      fail(storage.loc, "a task list is declared PERS (as in RAPID): PERS tasks " + name.text +
                            "{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];");
    if (ty == "tasks" && dim < 0)
      fail(name.end, "a task list is an array: PERS tasks " + name.text +
                         "{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];");
    if (cur().kind != Tok::kAssign) {
      const std::string form = ty == "robtarget"     ? " := [[x, y, z], [q1, q2, q3, q4]];"
                               : ty == "jointtarget" ? " := [[q1, q2, q3, q4, q5, q6, q7]];"
                                                     : " := [[\"T_ROB_L\"], [\"T_ROB_R\"]];";
      fail(cur().loc, "expected ':=' and a value: " + type.text + " " + name.text + " needs" +
                          form.substr(3, form.size() - 4));
    }
    take();
    const Value v = parse_value();
    expect_semi("the value of " + name.text);
    if (ty == "robtarget") {
      RobTarget r;
      r.name = name.text;
      r.loc = name.loc;
      const std::string shape = "[[x, y, z], [q1, q2, q3, q4]]";
      if (v.kind != Value::Kind::kList || v.items.size() != 2)
        fail(v.loc,
             "robtarget " + name.text + " is " + shape +
                 " (position in mm, orientation quaternion), found " +
                 (v.kind == Value::Kind::kList ? std::to_string(v.items.size()) + " components"
                                               : std::string("a single value")));
      numbers(v.items[0], r.pos_mm, "the position of " + name.text, "[x, y, z] in mm");
      numbers(v.items[1], r.quat_wxyz, "the orientation of " + name.text,
              "[q1, q2, q3, q4] (q1 scalar)");
      const auto& q = r.quat_wxyz;
      const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (std::abs(norm - 1.0) > 1e-3) {
        std::ostringstream os;
        os << "the orientation of " << name.text << " is not a unit quaternion (norm " << norm
           << "); divide q1..q4 by their norm";
        fail(v.items[1].loc, os.str());
      }
      p_.robtargets.push_back(r);
    } else if (ty == "jointtarget") {
      JointTarget j;
      j.name = name.text;
      j.loc = name.loc;
      const std::string shape = "[[q1, q2, q3, q4, q5, q6, q7]]";
      if (v.kind != Value::Kind::kList || v.items.size() != 1)
        fail(v.loc, "jointtarget " + name.text + " is " + shape +
                        " (seven joint angles in degrees, in kinematic-chain order); RAPID's "
                        "[[rax_1, ..., rax_6], [eax_a, ...]] form is not used");
      numbers(v.items[0], j.q_deg, "the joint angles of " + name.text, "[q1, ..., q7] in degrees");
      p_.jointtargets.push_back(j);
    } else {  // tasks
      TaskList tl;
      tl.name = name.text;
      tl.loc = name.loc;
      if (v.kind != Value::Kind::kList || static_cast<int>(v.items.size()) != dim)
        fail(v.loc, "task list " + name.text + " is declared with " + std::to_string(dim) +
                        " entries; give exactly " + std::to_string(dim) +
                        " entries like [[\"T_ROB_L\"], [\"T_ROB_R\"]]");
      for (const Value& e : v.items) {
        if (e.kind != Value::Kind::kList || e.items.size() != 1 ||
            e.items[0].kind != Value::Kind::kString)
          fail(e.loc, "each task list entry is [\"TASKNAME\"], e.g. [\"T_ROB_R\"]");
        const std::string& tn = e.items[0].str;
        if (!iequals(tn, "T_ROB_L") && !iequals(tn, "T_ROB_R"))
          fail(e.items[0].loc, "task \"" + tn +
                                   "\" is not an arm task: use \"T_ROB_L\" or "
                                   "\"T_ROB_R\"");
        for (const auto& seen : tl.tasks)
          if (iequals(seen, tn))
            fail(e.items[0].loc, "task \"" + tn + "\" appears twice in " + name.text);
        tl.tasks.push_back(tn);
      }
      p_.task_lists.push_back(tl);
    }
  }

  // ---- PROC main
  void parse_body(SourceLoc proc_loc) {
    for (;;) {
      if (at_kw("ENDPROC")) {
        p_.endproc_loc = take().loc;
        return;
      }
      if (cur().kind == Tok::kEof || at_kw("ENDMODULE"))
        fail(cur().loc, "missing ENDPROC: PROC main at " + loc_text(proc_loc) + " is not closed");
      parse_statement();
    }
  }

  Statement& add(StmtKind k, SourceLoc loc) {
    Statement s;
    s.kind = k;
    s.loc = loc;
    p_.statements.push_back(s);
    return p_.statements.back();
  }

  ConstraintTypes parse_types(const Token& str, const std::string& var) {
    ConstraintTypes ct;
    const std::string& s = str.text;
    if (s.size() != 6)
      fail(str.loc, var +
                        " needs 6 characters, one per TCP coordinate x y z rx ry rz (for "
                        "example \"222111\"), found " +
                        std::to_string(s.size()));
    for (std::size_t k = 0; k < 6; ++k) {
      const char c = s[k];
      if (c < '1' || c > '3') {
        static const char* const kCoord[] = {"x", "y", "z", "rx", "ry", "rz"};
        // The string's characters start one column after the opening quote.
        fail({str.loc.line, str.loc.col + 1 + static_cast<int>(k)},
             std::string("invalid constraint type '") + c + "' for " + kCoord[k] + " in " + var +
                 ": use 3 (hard), 2 (skill) or 1 (soft)");
      }
      ct.cls[k] = static_cast<ConstraintClass>(c - '0');
      ct.text[k] = c;
    }
    ct.text[6] = '\0';
    return ct;
  }

  std::vector<Arg> parse_args(const Token& instr) {
    std::vector<Arg> args;
    if (cur().kind == Tok::kSemi) return args;
    for (;;) {
      Arg a;
      if (cur().kind == Tok::kMinus || cur().kind == Tok::kPlus) {
        const Token sign = take();
        if (cur().kind != Tok::kNumber)
          fail(cur().loc, "expected a number after '" + sign.text + "', found " + describe(cur()));
        a.tok = take();
        a.tok.loc = sign.loc;
        if (sign.kind == Tok::kMinus) {
          a.tok.number = -a.tok.number;
          a.tok.text = "-" + a.tok.text;
        }
      } else if (cur().kind == Tok::kIdent || cur().kind == Tok::kNumber ||
                 cur().kind == Tok::kString) {
        a.tok = take();
      } else {
        fail(cur().loc, "expected an argument of " + instr.text + ", found " + describe(cur()));
      }
      while (cur().kind == Tok::kBackslash) {
        take();
        const Token opt = expect_ident("an optional argument name after '\\'");
        if (!iequals(opt.text, "ID"))
          fail(opt.loc, "optional argument \\" + opt.text +
                            " is not supported; the task language knows only \\ID:=n on moves");
        if (a.has_id) fail(opt.loc, "\\ID is given twice");
        expect(Tok::kAssign, "':=' after \\ID");
        a.id_value = expect(Tok::kNumber, "the integer move identifier after \\ID:=");
        a.has_id = true;
      }
      args.push_back(std::move(a));
      if (accept(Tok::kComma)) continue;
      if (cur().kind == Tok::kSemi) return args;
      if (cur().loc.line != prev().loc.line || cur().kind == Tok::kEof)
        fail(prev().end, "expected ';' at the end of the " + instr.text + " instruction");
      fail(prev().end, "expected ',' or ';' after the argument of " + instr.text + ", found " +
                           describe(cur()));
    }
  }

  void arity(const Token& instr, const std::vector<Arg>& args, std::size_t n,
             const std::string& form) {
    if (args.size() == n) return;
    const SourceLoc at = args.size() > n ? args[n].tok.loc : instr.loc;
    fail(at, instr.text + " takes " + std::to_string(n) + " argument" + (n == 1 ? "" : "s") + " (" +
                 form + "), found " + std::to_string(args.size()));
  }

  void no_id(const std::vector<Arg>& args) {
    for (const auto& a : args)
      if (a.has_id) fail(a.id_value.loc, "\\ID belongs to MoveL, MoveJ and MoveAbsJ only");
  }

  std::string name_arg(const Token& instr, const Arg& a, const std::string& what) {
    if (a.tok.kind != Tok::kIdent)
      fail(a.tok.loc, instr.text + " expects " + what + ", found " + describe(a.tok));
    return a.tok.text;
  }

  void parse_statement() {
    const Token head = cur();
    if (head.kind != Tok::kIdent)
      fail(head.loc, "expected an instruction or an assignment, found " + describe(head));
    take();
    const int idx = static_cast<int>(p_.statements.size());
    if (cur().kind == Tok::kAssign) {
      take();
      parse_assignment(head);
      return;
    }
    const std::string h = lower(head.text);
    if (h == "activatecollavsystem" || h == "deactivatecollavsystem") {
      if (cur().kind != Tok::kSemi && cur().loc.line == head.loc.line && cur().kind != Tok::kEof)
        fail(cur().loc, head.text + " takes no arguments; write " + head.text + ";");
      expect_semi(head.text);
      add(h[0] == 'a' ? StmtKind::kActivate : StmtKind::kDeactivate, head.loc);
      return;
    }
    if (h == "waituntil") {
      bool negated = false;
      if (at_kw("NOT")) {
        take();
        negated = true;
      }
      const Token f = cur();
      Flag flag{};
      if (f.kind != Tok::kIdent || !parse_flag(f.text, flag))
        fail(f.loc,
             "WaitUntil waits on a flag: taskStart, robTransReq, robTransAll or "
             "robTaskCompl, optionally with NOT; found " +
                 describe(f) + (f.kind == Tok::kIdent ? did_you_mean(f.text, flag_names()) : ""));
      take();
      expect_semi("WaitUntil " + f.text);
      Statement& s = add(StmtKind::kWaitUntil, head.loc);
      s.flag = flag;
      s.value = !negated;
      return;
    }
    if (h == "waittime") {
      const auto args = parse_args(head);
      take();  // ';'
      arity(head, args, 1, "the time in seconds");
      no_id(args);
      if (args[0].tok.kind != Tok::kNumber || args[0].tok.number < 0.0 ||
          args[0].tok.number > 3600.0)
        fail(args[0].tok.loc,
             "WaitTime takes a time in seconds from 0 to 3600, found " + describe(args[0].tok));
      add(StmtKind::kWaitTime, head.loc).wait_s = args[0].tok.number;
      return;
    }
    if (h == "movel" || h == "movej" || h == "moveabsj") {
      const auto args = parse_args(head);
      take();
      arity(head, args, 4, "target, speed, zone, tool");
      const StmtKind kind = h == "movel"   ? StmtKind::kMoveL
                            : h == "movej" ? StmtKind::kMoveJ
                                           : StmtKind::kMoveAbsJ;
      Statement s;
      s.kind = kind;
      s.loc = head.loc;
      const std::string target = name_arg(head, args[0], "a target name first");
      for (std::size_t k = 1; k < 4; ++k)
        if (args[k].has_id)
          fail(args[k].id_value.loc, "\\ID goes right after the target: " + head.text + " " +
                                         target + " \\ID:=10, v100, fine, tool0;");
      if (args[0].has_id) {
        const double id = args[0].id_value.number;
        if (id != std::floor(id) || id < 0 || id > 1e6)
          fail(args[0].id_value.loc, "\\ID must be an integer from 0 to 1000000");
        s.move.sync_id = static_cast<int>(id);
        id_locs_.push_back({idx, args[0].id_value.loc});
      }
      parse_speed(args[1], s.move);
      parse_zone(args[2], s.move);
      const Arg& tool = args[3];
      if (tool.tok.kind != Tok::kIdent || !iequals(tool.tok.text, "tool0"))
        fail(tool.tok.loc, "tool " + describe(tool.tok) +
                               " is not supported: write tool0 (the TCP is the flange of the "
                               "robot model)");
      p_.statements.push_back(s);
      refs_.push_back({idx, target, args[0].tok.loc, PendingRef::Role::kTarget});
      return;
    }
    if (h == "syncmoveon" || h == "waitsynctask") {
      const auto args = parse_args(head);
      take();
      arity(head, args, 2, "syncident, task list");
      no_id(args);
      const std::string id = name_arg(head, args[0], "a syncident name");
      const std::string tl = name_arg(head, args[1], "a task list name");
      add(h == "syncmoveon" ? StmtKind::kSyncMoveOn : StmtKind::kWaitSyncTask, head.loc);
      refs_.push_back({idx, id, args[0].tok.loc, PendingRef::Role::kSyncIdent});
      refs_.push_back({idx, tl, args[1].tok.loc, PendingRef::Role::kTasks});
      return;
    }
    if (h == "syncmoveoff") {
      const auto args = parse_args(head);
      take();
      arity(head, args, 1, "syncident");
      no_id(args);
      const std::string id = name_arg(head, args[0], "a syncident name");
      add(StmtKind::kSyncMoveOff, head.loc);
      refs_.push_back({idx, id, args[0].tok.loc, PendingRef::Role::kSyncIdent});
      return;
    }
    if (is_routine_instruction(head.text))
      fail(head.loc, head.text +
                         " belongs to the interrupt-driven communication routine (section "
                         "4.4.4), which the emulated IRC5 runs itself; task programs do not "
                         "call it");
    bool is_flag_or_var = false;
    for (const auto& n : assignable_names())
      is_flag_or_var |= iequals(n, head.text);
    if (is_flag_or_var)
      fail(prev().end, "expected ':=' after " + head.text + ", found " + describe(cur()));
    fail(
        head.loc, "unknown instruction '" + head.text + "'" + [&] {
          const std::string d = did_you_mean(head.text, instruction_names());
          return d.empty() ? std::string(
                                 "; see docs/task-language.md for the "
                                 "instructions of the task language")
                           : d;
        }());
  }

  void parse_speed(const Arg& a, MoveArgs& m) {
    const std::string msg =
        "speed must be vN with N from 1 to 7000 (TCP speed in mm/s) or vmax, found " +
        describe(a.tok);
    if (a.tok.kind != Tok::kIdent) fail(a.tok.loc, msg);
    const std::string s = lower(a.tok.text);
    if (s == "vmax") {
      m.vmax = true;
      return;
    }
    if (s.size() < 2 || s[0] != 'v' || s.size() > 5 ||
        !std::all_of(s.begin() + 1, s.end(), [](char c) { return std::isdigit(c) != 0; }))
      fail(a.tok.loc, msg);
    const int n = std::atoi(s.c_str() + 1);
    if (n < 1 || n > 7000) fail(a.tok.loc, msg);
    m.speed_mmps = n;
  }

  void parse_zone(const Arg& a, MoveArgs& m) {
    const std::string msg =
        "zone must be zN with N from 0 to 200 (fly-by radius in mm) or fine, found " +
        describe(a.tok);
    if (a.tok.kind != Tok::kIdent) fail(a.tok.loc, msg);
    const std::string s = lower(a.tok.text);
    if (s == "fine") {
      m.fine = true;
      return;
    }
    if (s.size() < 2 || s[0] != 'z' || s.size() > 4 ||
        !std::all_of(s.begin() + 1, s.end(), [](char c) { return std::isdigit(c) != 0; }))
      fail(a.tok.loc, msg);
    const int n = std::atoi(s.c_str() + 1);
    if (n > 200) fail(a.tok.loc, msg);
    m.zone_mm = n;
  }

  void parse_assignment(const Token& lhs) {
    const std::string l = lower(lhs.text);
    if (l == "consttype" || l == "reltype") {
      const Token v = cur();
      if (v.kind != Tok::kString)
        fail(v.loc, lhs.text + " takes a string of six characters such as \"222111\", found " +
                        describe(v));
      take();
      expect_semi("the value of " + lhs.text);
      Statement& s = add(l == "consttype" ? StmtKind::kConstType : StmtKind::kRelType, lhs.loc);
      s.types = parse_types(v, lhs.text);
      return;
    }
    Flag flag{};
    if (parse_flag(lhs.text, flag)) {
      const Token v = cur();
      if (v.kind != Tok::kIdent || (!iequals(v.text, "TRUE") && !iequals(v.text, "FALSE")))
        fail(v.loc, lhs.text + " is a flag: assign TRUE or FALSE, found " + describe(v));
      take();
      expect_semi("the value of " + lhs.text);
      Statement& s = add(StmtKind::kSetFlag, lhs.loc);
      s.flag = flag;
      s.value = iequals(v.text, "TRUE");
      return;
    }
    for (const auto& d : declared_)
      if (iequals(d.name, lhs.text))
        fail(lhs.loc, "'" + lhs.text + "' is data declared at " + loc_text(d.loc) +
                          " and cannot be assigned in PROC main");
    fail(lhs.loc, "unknown variable '" + lhs.text +
                      "': a program assigns constType, relType, robTransReq, robTransAll and "
                      "robTaskCompl" +
                      did_you_mean(lhs.text, assignable_names()));
  }

  // ---- name resolution
  template <class T>
  int find(const std::vector<T>& v, const std::string& name) const {
    for (std::size_t k = 0; k < v.size(); ++k)
      if (iequals(v[k].name, name)) return static_cast<int>(k);
    return -1;
  }

  std::string declared_type(const std::string& name) const {
    if (find(p_.robtargets, name) >= 0) return "a robtarget";
    if (find(p_.jointtargets, name) >= 0) return "a jointtarget";
    if (find(p_.syncidents, name) >= 0) return "a syncident";
    if (find(p_.task_lists, name) >= 0) return "a task list";
    return "";
  }

  template <class T>
  std::string suggest(const std::vector<T>& v, const std::string& name) const {
    std::vector<std::string> names;
    for (const auto& e : v)
      names.push_back(e.name);
    return did_you_mean(name, names);
  }

  static std::string undeclared(const std::string& what, const std::string& name,
                                const std::string& suggestion, const std::string& hint) {
    return "undeclared " + what + " '" + name + "'" +
           (suggestion.empty() ? ": " + hint : suggestion);
  }

  void resolve() {
    for (const PendingRef& r : refs_) {
      Statement& s = p_.statements[static_cast<std::size_t>(r.statement)];
      const std::string other = declared_type(r.name);
      if (r.role == PendingRef::Role::kTarget) {
        const bool joint = s.kind == StmtKind::kMoveAbsJ;
        const int k = joint ? find(p_.jointtargets, r.name) : find(p_.robtargets, r.name);
        if (k >= 0) {
          s.move.target = k;
          continue;
        }
        const std::string instr = stmt_kind_name(s.kind);
        if (!other.empty()) {
          fail(r.loc, instr + " needs " + (joint ? "a jointtarget" : "a robtarget") + ", but '" +
                          r.name + "' is " + other +
                          (joint ? "; use MoveL or MoveJ for robtargets"
                                 : (other == "a jointtarget"
                                        ? "; use MoveAbsJ " + r.name + ", ... for joint targets"
                                        : "")));
        }
        fail(r.loc,
             undeclared(
                 "target", r.name,
                 joint ? suggest(p_.jointtargets, r.name) : suggest(p_.robtargets, r.name),
                 "declare it at module level, e.g. " +
                     (joint ? "CONST jointtarget " + r.name + " := [[0, 0, 0, 0, 0, 0, 0]];"
                            : "CONST robtarget " + r.name + " := [[400, 0, 200], [0, 0, 1, 0]];")));
      } else if (r.role == PendingRef::Role::kSyncIdent) {
        const int k = find(p_.syncidents, r.name);
        if (k < 0)
          fail(r.loc, other.empty()
                          ? undeclared("syncident", r.name, suggest(p_.syncidents, r.name),
                                       "declare it with VAR syncident " + r.name + ";")
                          : "'" + r.name + "' is " + other + ", not a syncident");
        s.syncident = k;
      } else {
        const int k = find(p_.task_lists, r.name);
        if (k < 0)
          fail(r.loc, other.empty()
                          ? undeclared("task list", r.name, suggest(p_.task_lists, r.name),
                                       "declare it with PERS tasks " + r.name +
                                           "{2} := [[\"T_ROB_L\"], [\"T_ROB_R\"]];")
                          : "'" + r.name + "' is " + other + ", not a task list");
        const TaskList& tl = p_.task_lists[static_cast<std::size_t>(k)];
        bool self = false;
        for (const auto& t : tl.tasks)
          self |= iequals(t, p_.module);
        if (!self || tl.tasks.size() < 2)
          fail(r.loc, "task list " + tl.name + " must name both arm tasks, this one (" + p_.module +
                          ") and the other arm's: [[\"T_ROB_L\"], [\"T_ROB_R\"]]");
        s.tasks = k;
      }
    }
  }

  // ---- protocol and structure checks: an abstract run of the straight-line program against
  // the communication routine of section 4.4 (flags change only when the routine answers).
  void check_protocol() {
    enum class Phase : std::uint8_t { kOff, kActivating, kOn, kDeactivating, kDone };
    Phase phase = Phase::kOff;
    bool pending_transition = false;
    SourceLoc trans_loc{}, activate_loc{}, compl_loc{}, sync_loc{}, trans_all_loc{};
    bool rob_trans_all = false;  // value as last known to the program
    bool rob_task_compl = false;
    int skill = -1;
    bool skill_sent = false;  // the current skill's types reached the routine
    bool in_sync = false;
    const std::string mod = p_.module;

    auto close_skill = [&](int end) {
      if (skill < 0) return;
      Skill& sk = p_.skills[static_cast<std::size_t>(skill)];
      sk.end_statement = end;
      if (sk.has_rel && !sk.dual_arm)
        fail(sk.rel_loc, "relType is set for skill " + std::to_string(sk.number) +
                             ", but that skill has no SyncMoveOn block: remove relType or "
                             "synchronise the skill's moves with the other arm");
    };
    auto task_start_eventually = [&] { return phase == Phase::kActivating || phase == Phase::kOn; };

    for (std::size_t k = 0; k < p_.statements.size(); ++k) {
      Statement& s = p_.statements[k];
      s.skill = skill;
      switch (s.kind) {
        case StmtKind::kConstType: {
          if (in_sync)
            fail(s.loc, "constType cannot change inside the SyncMoveOn block of " +
                            loc_text(sync_loc) +
                            ": end it with SyncMoveOff, change the skill, then synchronise again");
          if (phase == Phase::kDeactivating || phase == Phase::kDone)
            fail(s.loc, "constType after the task completion (robTaskCompl at " +
                            loc_text(compl_loc) + ") starts no skill; move it before");
          if (pending_transition)
            fail(s.loc, "constType changes while the transition requested at " +
                            loc_text(trans_loc) +
                            " is pending; write WaitUntil robTransAll; first");
          if (skill >= 0 && !skill_sent)
            fail(s.loc, "skill " + std::to_string(skill + 1) + " (constType at " +
                            loc_text(p_.skills[static_cast<std::size_t>(skill)].loc) +
                            ") is never sent to the collision avoidance system: " +
                            (phase == Phase::kOff
                                 ? std::string("activateCollAvSystem sends only the last "
                                               "constType before it; remove one of the two")
                                 : std::string("add robTransReq := TRUE; WaitUntil "
                                               "robTransAll; robTransAll := FALSE; after it")));
          close_skill(static_cast<int>(k));
          Skill sk;
          sk.number = static_cast<int>(p_.skills.size()) + 1;
          sk.types = s.types;
          sk.loc = s.loc;
          sk.first_statement = static_cast<int>(k);
          p_.skills.push_back(sk);
          skill = static_cast<int>(p_.skills.size()) - 1;
          s.skill = skill;
          skill_sent = false;
          break;
        }
        case StmtKind::kRelType: {
          if (skill < 0) fail(s.loc, "relType belongs to a skill: assign constType before it");
          Skill& sk = p_.skills[static_cast<std::size_t>(skill)];
          if (in_sync)
            fail(s.loc, "relType cannot change inside the SyncMoveOn block of " +
                            loc_text(sync_loc) + "; set it right after the skill's constType");
          if (sk.has_rel)
            fail(s.loc, "relType is already set for skill " + std::to_string(sk.number) + " at " +
                            loc_text(sk.rel_loc) + "; keep one");
          if (skill_sent)
            fail(s.loc, "relType must be set before skill " + std::to_string(sk.number) +
                            " is requested (activateCollAvSystem or robTransReq := TRUE); "
                            "move it up, right after the skill's constType");
          sk.has_rel = true;
          sk.rel = s.types;
          sk.rel_loc = s.loc;
          break;
        }
        case StmtKind::kActivate:
          if (phase != Phase::kOff)
            fail(s.loc, "the collision avoidance system is already activated at " +
                            loc_text(activate_loc) + "; activate it once per program");
          if (skill < 0)
            fail(s.loc,
                 "activateCollAvSystem sends the first skill's constraint types: assign "
                 "constType (e.g. constType := \"222111\";) before it");
          phase = Phase::kActivating;
          activate_loc = s.loc;
          skill_sent = true;
          break;
        case StmtKind::kDeactivate:
        case StmtKind::kSetFlag: {
          const bool deact = s.kind == StmtKind::kDeactivate;
          if (deact || s.flag == Flag::kRobTaskCompl) {
            const std::string what = deact ? "deactivateCollAvSystem" : "robTaskCompl := TRUE";
            if (!deact && !s.value)
              fail(s.loc,
                   "robTaskCompl is set once, at the end of the task, and cannot be "
                   "cleared");
            if (phase == Phase::kOff)
              fail(s.loc, what +
                              " requests deactivation, but the collision avoidance system "
                              "was never activated: call activateCollAvSystem; first");
            if (phase == Phase::kActivating)
              fail(s.loc, what + " before the activation of " + loc_text(activate_loc) +
                              " is answered: write WaitUntil taskStart; first");
            if (phase != Phase::kOn)
              fail(s.loc, "deactivation is already requested at " + loc_text(compl_loc));
            if (pending_transition)
              fail(s.loc, what + " while the transition requested at " + loc_text(trans_loc) +
                              " is pending: write WaitUntil robTransAll; first");
            if (in_sync)
              fail(s.loc, what + " inside the SyncMoveOn block of " + loc_text(sync_loc) +
                              ": write SyncMoveOff first");
            compl_loc = s.loc;
            rob_task_compl = true;
            phase = deact ? Phase::kDone : Phase::kDeactivating;
            break;
          }
          if (s.flag == Flag::kTaskStart)
            fail(s.loc,
                 "taskStart is set by the communication routine when activation and "
                 "deactivation are answered; programs only wait on it");
          if (s.flag == Flag::kRobTransReq) {
            if (!s.value)
              fail(s.loc,
                   "robTransReq is cleared by the communication routine when the "
                   "transition is done; the program only sets it TRUE");
            if (phase == Phase::kOff)
              fail(s.loc,
                   "a skill transition needs the collision avoidance system active: call "
                   "activateCollAvSystem; and WaitUntil taskStart; first");
            if (phase == Phase::kActivating)
              fail(s.loc, "robTransReq := TRUE before the activation of " + loc_text(activate_loc) +
                              " is answered: write WaitUntil taskStart; first");
            if (phase != Phase::kOn)
              fail(s.loc, "no skill transition after the task completion (robTaskCompl at " +
                              loc_text(compl_loc) + ")");
            if (pending_transition)
              fail(s.loc, "a skill transition is already requested at " + loc_text(trans_loc) +
                              "; write WaitUntil robTransAll; before requesting another");
            if (rob_trans_all)
              fail(s.loc, "robTransAll is still TRUE from the transition of " +
                              loc_text(trans_all_loc) +
                              ", so this transition's WaitUntil robTransAll would pass at "
                              "once; reset it first with robTransAll := FALSE;");
            if (skill_sent)
              fail(s.loc,
                   "no new skill to go to: assign the next skill's constType before "
                   "robTransReq := TRUE");
            pending_transition = true;
            trans_loc = s.loc;
            skill_sent = true;
            break;
          }
          // robTransAll
          if (s.value)
            fail(s.loc,
                 "robTransAll is set by the communication routine when a transition is "
                 "done; the program only resets it with robTransAll := FALSE;");
          if (pending_transition)
            fail(s.loc, "robTransAll := FALSE while the transition requested at " +
                            loc_text(trans_loc) +
                            " is pending races with the routine; reset it after WaitUntil "
                            "robTransAll;");
          rob_trans_all = false;
          break;
        }
        case StmtKind::kWaitUntil: {
          // Values the flags reach once every pending request is answered.
          bool eventually = false;
          bool observes = false;  // the wait completes a pending request
          switch (s.flag) {
            case Flag::kTaskStart:
              eventually = task_start_eventually();
              observes = s.value ? phase == Phase::kActivating : phase == Phase::kDeactivating;
              break;
            case Flag::kRobTransReq:
              eventually = false;
              observes = !s.value && pending_transition;
              break;
            case Flag::kRobTransAll:
              eventually = rob_trans_all || pending_transition;
              observes = s.value && pending_transition;
              break;
            case Flag::kRobTaskCompl:
              eventually = rob_task_compl;
              break;
          }
          if (eventually != s.value) {
            std::string why;
            switch (s.flag) {
              case Flag::kTaskStart:
                why = s.value
                          ? (phase == Phase::kOff
                                 ? "the system is not activated: call activateCollAvSystem; "
                                   "first"
                                 : "the task completion was requested at " + loc_text(compl_loc))
                          : "taskStart stays TRUE until the task completion is requested "
                            "with robTaskCompl := TRUE;";
                break;
              case Flag::kRobTransReq:
                why = "only the program sets robTransReq; wait on robTransAll instead";
                break;
              case Flag::kRobTransAll:
                why = s.value ? "no skill transition is requested: set robTransReq := TRUE; "
                                "first"
                              : (pending_transition
                                     ? "the pending transition sets robTransAll; wait on "
                                       "robTransAll instead"
                                     : "robTransAll stays TRUE until the program resets it "
                                       "with robTransAll := FALSE;");
                break;
              case Flag::kRobTaskCompl:
                why = "only the program sets robTaskCompl";
                break;
            }
            fail(s.loc, std::string("WaitUntil ") + (s.value ? "" : "NOT ") + flag_name(s.flag) +
                            " can never end: " + why);
          }
          if (observes) {
            if (s.flag == Flag::kTaskStart) {
              phase = s.value ? Phase::kOn : Phase::kDone;
            } else {
              pending_transition = false;
              rob_trans_all = true;
              trans_all_loc = trans_loc;
            }
          }
          break;
        }
        case StmtKind::kWaitTime:
          break;
        case StmtKind::kMoveL:
        case StmtKind::kMoveJ:
        case StmtKind::kMoveAbsJ: {
          const std::string instr = stmt_kind_name(s.kind);
          if (phase == Phase::kActivating)
            fail(s.loc, instr +
                            " before the collision avoidance system is active: add "
                            "WaitUntil taskStart; after activateCollAvSystem (" +
                            loc_text(activate_loc) + ")");
          if (pending_transition)
            fail(s.loc, instr + " while the skill transition requested at " + loc_text(trans_loc) +
                            " is pending: add WaitUntil robTransAll; before it");
          if (phase == Phase::kOn && !skill_sent)
            fail(s.loc, "skill " + std::to_string(skill + 1) + " (constType at " +
                            loc_text(p_.skills[static_cast<std::size_t>(skill)].loc) +
                            ") has not been requested: add robTransReq := TRUE; WaitUntil "
                            "robTransAll; robTransAll := FALSE; before this move");
          if (phase == Phase::kDeactivating)
            fail(s.loc, instr +
                            " while the collision avoidance system is being deactivated "
                            "(robTaskCompl at " +
                            loc_text(compl_loc) +
                            "): add WaitUntil NOT taskStart; first, or use "
                            "deactivateCollAvSystem;");
          s.in_sync = in_sync;
          const SourceLoc id_loc = [&] {
            for (const auto& [st, l] : id_locs_)
              if (st == static_cast<int>(k)) return l;
            return s.loc;
          }();
          if (in_sync && s.move.sync_id < 0)
            fail(s.loc, instr + " inside the SyncMoveOn block of " + loc_text(sync_loc) +
                            " needs a move identifier shared with the other arm: " + instr +
                            " <target> \\ID:=10, ...;");
          if (!in_sync && s.move.sync_id >= 0)
            fail(id_loc,
                 "\\ID is for synchronised moves only, between SyncMoveOn and "
                 "SyncMoveOff; remove it");
          break;
        }
        case StmtKind::kSyncMoveOn: {
          if (in_sync)
            fail(s.loc, "already synchronised since the SyncMoveOn of " + loc_text(sync_loc) +
                            ": write SyncMoveOff first");
          if (pending_transition)
            fail(s.loc, "SyncMoveOn while the skill transition requested at " +
                            loc_text(trans_loc) + " is pending: add WaitUntil robTransAll; first");
          if (phase == Phase::kOn && skill >= 0) {
            Skill& sk = p_.skills[static_cast<std::size_t>(skill)];
            if (!sk.has_rel)
              fail(s.loc, "synchronised moves make skill " + std::to_string(sk.number) +
                              " a dual-arm skill, which needs the relative-pose constraint "
                              "types: add relType := \"333333\"; after its constType (" +
                              loc_text(sk.loc) + ")");
          }
          if (skill >= 0) p_.skills[static_cast<std::size_t>(skill)].dual_arm = true;
          in_sync = true;
          sync_loc = s.loc;
          break;
        }
        case StmtKind::kSyncMoveOff:
          if (!in_sync) fail(s.loc, "SyncMoveOff without a preceding SyncMoveOn");
          in_sync = false;
          break;
        case StmtKind::kWaitSyncTask:
          if (in_sync)
            fail(s.loc, "WaitSyncTask inside the SyncMoveOn block of " + loc_text(sync_loc) +
                            ": the arms are already synchronised; move it before SyncMoveOn or "
                            "after SyncMoveOff");
          break;
      }
    }
    const SourceLoc end = p_.endproc_loc;
    if (in_sync)
      fail(end, "PROC main ends in synchronised mode (SyncMoveOn at " + loc_text(sync_loc) +
                    "): add SyncMoveOff before ENDPROC");
    if (pending_transition)
      fail(end, "PROC main ends while the transition requested at " + loc_text(trans_loc) +
                    " is pending: add WaitUntil robTransAll;");
    if (phase == Phase::kActivating)
      fail(end, "PROC main ends before the activation of " + loc_text(activate_loc) +
                    " is answered: add WaitUntil taskStart;");
    if (phase == Phase::kOn)
      fail(end,
           "PROC main ends with the collision avoidance system active: end the task with "
           "robTaskCompl := TRUE; (section 4.4.5)");
    if (phase == Phase::kOff && skill >= 0)
      fail(p_.skills[0].loc,
           "constType is set but the collision avoidance system is never "
           "activated: add activateCollAvSystem; and WaitUntil taskStart; "
           "after it");
    close_skill(static_cast<int>(p_.statements.size()));
  }

  std::vector<Token> t_;
  std::size_t i_ = 0;
  const std::string& file_;
  Program p_;
  std::vector<DeclName> declared_;
  std::vector<PendingRef> refs_;
  std::vector<std::pair<int, SourceLoc>> id_locs_;
};

std::string module_label(const Program& p) {
  return p.module + " (" + p.file + ")";
}

struct SyncEvent {
  const Statement* s;
  int index;
};

std::vector<SyncEvent> sync_events(const Program& p) {
  std::vector<SyncEvent> ev;
  for (std::size_t k = 0; k < p.statements.size(); ++k) {
    const auto kind = p.statements[k].kind;
    if (kind == StmtKind::kSyncMoveOn || kind == StmtKind::kSyncMoveOff ||
        kind == StmtKind::kWaitSyncTask)
      ev.push_back({&p.statements[k], static_cast<int>(k)});
  }
  return ev;
}

std::string event_text(const Program& p, const Statement& s) {
  return std::string(stmt_kind_name(s.kind)) + " " +
         p.syncidents[static_cast<std::size_t>(s.syncident)].name;
}

}  // namespace

TaskProgramError::TaskProgramError(std::string file, SourceLoc loc, std::string message)
    : std::runtime_error(file + ":" + std::to_string(loc.line) + ":" + std::to_string(loc.col) +
                         ": " + message),
      file_(std::move(file)),
      loc_(loc),
      message_(std::move(message)) {}

const char* flag_name(Flag f) noexcept {
  switch (f) {
    case Flag::kTaskStart:
      return "taskStart";
    case Flag::kRobTransReq:
      return "robTransReq";
    case Flag::kRobTransAll:
      return "robTransAll";
    case Flag::kRobTaskCompl:
      return "robTaskCompl";
  }
  return "?";
}

const char* stmt_kind_name(StmtKind k) noexcept {
  switch (k) {
    case StmtKind::kConstType:
      return "constType";
    case StmtKind::kRelType:
      return "relType";
    case StmtKind::kActivate:
      return "activateCollAvSystem";
    case StmtKind::kDeactivate:
      return "deactivateCollAvSystem";
    case StmtKind::kSetFlag:
      return "assignment";
    case StmtKind::kWaitUntil:
      return "WaitUntil";
    case StmtKind::kWaitTime:
      return "WaitTime";
    case StmtKind::kMoveL:
      return "MoveL";
    case StmtKind::kMoveJ:
      return "MoveJ";
    case StmtKind::kMoveAbsJ:
      return "MoveAbsJ";
    case StmtKind::kSyncMoveOn:
      return "SyncMoveOn";
    case StmtKind::kSyncMoveOff:
      return "SyncMoveOff";
    case StmtKind::kWaitSyncTask:
      return "WaitSyncTask";
  }
  return "?";
}

Program parse_task_program(std::string_view source, const std::string& file) {
  Lexer lx(source, file);
  Parser ps(lx.run(), file);
  return ps.run();
}

Program load_task_program(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TaskProgramError(path, {0, 0}, "cannot open the program file: check the path");
  std::ostringstream os;
  os << in.rdbuf();
  return parse_task_program(os.str(), path);
}

void check_task_set(const std::vector<Program>& programs) {
  const Program* by_arm[2] = {nullptr, nullptr};
  for (const Program& p : programs) {
    if (by_arm[p.arm] != nullptr)
      throw TaskProgramError(p.file, p.module_loc,
                             "a program for " + p.module + " is already given (" +
                                 by_arm[p.arm]->file + "); give one program per arm");
    by_arm[p.arm] = &p;
  }
  for (const Program& p : programs) {
    const Program* other = by_arm[1 - p.arm];
    const char* other_name = p.arm == 0 ? "T_ROB_R" : "T_ROB_L";
    for (const Statement& s : p.statements) {
      if (s.tasks >= 0 && other == nullptr)
        throw TaskProgramError(
            p.file, s.loc,
            std::string(stmt_kind_name(s.kind)) + " synchronises with " + other_name +
                ", but no program for " + other_name +
                " is given: check both arms' programs together (tcss-irc5 --check LEFT RIGHT)");
    }
  }
  const Program* a = by_arm[0];
  const Program* b = by_arm[1];
  if (a == nullptr || b == nullptr) return;
  const auto ea = sync_events(*a);
  const auto eb = sync_events(*b);
  const std::size_t n = std::min(ea.size(), eb.size());
  for (std::size_t k = 0; k < n; ++k) {
    const Statement& sa = *ea[k].s;
    const Statement& sb = *eb[k].s;
    const bool same =
        sa.kind == sb.kind && iequals(a->syncidents[static_cast<std::size_t>(sa.syncident)].name,
                                      b->syncidents[static_cast<std::size_t>(sb.syncident)].name);
    if (!same)
      throw TaskProgramError(a->file, sa.loc,
                             event_text(*a, sa) + " meets " + event_text(*b, sb) + " in " +
                                 module_label(*b) + " at " + loc_text(sb.loc) +
                                 ": both arms must pass the same sync points in the same order");
    if (sa.kind != StmtKind::kSyncMoveOn) continue;
    // Pair the synchronised moves of the two blocks by \ID.
    std::vector<const Statement*> ma, mb;
    for (std::size_t i = static_cast<std::size_t>(ea[k].index) + 1;
         i < a->statements.size() && a->statements[i].kind != StmtKind::kSyncMoveOff; ++i)
      if (a->statements[i].move.sync_id >= 0) ma.push_back(&a->statements[i]);
    for (std::size_t i = static_cast<std::size_t>(eb[k].index) + 1;
         i < b->statements.size() && b->statements[i].kind != StmtKind::kSyncMoveOff; ++i)
      if (b->statements[i].move.sync_id >= 0) mb.push_back(&b->statements[i]);
    const std::size_t m = std::min(ma.size(), mb.size());
    for (std::size_t i = 0; i < m; ++i) {
      if (ma[i]->move.sync_id != mb[i]->move.sync_id)
        throw TaskProgramError(a->file, ma[i]->loc,
                               std::string(stmt_kind_name(ma[i]->kind)) +
                                   " \\ID:=" + std::to_string(ma[i]->move.sync_id) +
                                   " pairs with \\ID:=" + std::to_string(mb[i]->move.sync_id) +
                                   " in " + module_label(*b) + " at " + loc_text(mb[i]->loc) +
                                   ": synchronised moves pair up in order with equal \\ID");
    }
    if (ma.size() != mb.size()) {
      const bool a_longer = ma.size() > mb.size();
      const Program& lp = a_longer ? *a : *b;
      const Program& sp = a_longer ? *b : *a;
      const Statement& extra = a_longer ? *ma[m] : *mb[m];
      throw TaskProgramError(lp.file, extra.loc,
                             std::string(stmt_kind_name(extra.kind)) +
                                 " \\ID:=" + std::to_string(extra.move.sync_id) +
                                 " has no partner in " + module_label(sp) +
                                 ": both arms make the same number of synchronised moves");
    }
    // A dual-arm skill's relative-pose types must agree.
    if (sa.skill >= 0 && sb.skill >= 0) {
      const Skill& ka = a->skills[static_cast<std::size_t>(sa.skill)];
      const Skill& kb = b->skills[static_cast<std::size_t>(sb.skill)];
      if (ka.has_rel && kb.has_rel &&
          std::string(ka.rel.text.data()) != std::string(kb.rel.text.data()))
        throw TaskProgramError(a->file, ka.rel_loc,
                               std::string("relType \"") + ka.rel.text.data() +
                                   "\" differs from \"" + kb.rel.text.data() + "\" in " +
                                   module_label(*b) + " at " + loc_text(kb.rel_loc) +
                                   ": the relative pose of a dual-arm skill is one constraint "
                                   "shared by both arms");
    }
  }
  if (ea.size() != eb.size()) {
    const bool a_longer = ea.size() > eb.size();
    const Program& lp = a_longer ? *a : *b;
    const Program& sp = a_longer ? *b : *a;
    const Statement& extra = *(a_longer ? ea[n].s : eb[n].s);
    throw TaskProgramError(lp.file, extra.loc,
                           event_text(lp, extra) + " has no matching " + event_text(lp, extra) +
                               " in " + module_label(sp) +
                               ": add it there, in the same order, or the arms wait forever");
  }
}

std::string format_skills(const Program& p) {
  std::string out = p.file + ": " + p.module + ":";
  if (p.skills.empty()) return out + " no skills";
  for (std::size_t k = 0; k < p.skills.size(); ++k) {
    const Skill& s = p.skills[k];
    out += (k == 0 ? " skill " : ", skill ") + std::to_string(s.number) + " \"" +
           s.types.text.data() + "\"";
    if (s.has_rel) out += std::string(" rel \"") + s.rel.text.data() + "\"";
    out += " (line " + std::to_string(s.loc.line) + ")";
  }
  return out;
}

}  // namespace tcss::sim
