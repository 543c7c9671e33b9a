#include "engine/robot/ur/urscript.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

namespace cairn::robot::ur::urscript {
namespace {

const std::set<std::string>& Functions() {
  static const std::set<std::string> functions{
      "movej",   "movel",       "stopj", "stopl", "set_tool_digital_out",
      "set_tcp", "set_payload", "sleep", "sync",  "textmsg"};
  return functions;
}

std::string Trim(const std::string& text) {
  size_t begin = 0;
  size_t end = text.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
  return text.substr(begin, end - begin);
}

// A recursive-descent reader of one call's argument list.
class LineParser {
 public:
  LineParser(const std::string& text, int line) : text_(text), line_(line) {}

  Call ParseCall() {
    Call call;
    call.line = line_;
    call.source = text_;
    call.function = Identifier();
    if (call.function.empty()) Fail("expected a function call");
    if (Functions().count(call.function) == 0) {
      Fail("unsupported URScript function '" + call.function + "'");
    }
    Expect('(');
    Skip();
    if (Peek() != ')') {
      while (true) {
        Skip();
        const size_t mark = at_;
        const std::string name = Identifier();
        Skip();
        if (!name.empty() && Peek() == '=' && name != "True" && name != "False") {
          ++at_;
          call.named[name] = Value();
        } else {
          at_ = mark;
          if (!call.named.empty()) Fail("a positional argument after a named one");
          call.positional.push_back(Value());
        }
        Skip();
        if (Peek() == ',') {
          ++at_;
          continue;
        }
        break;
      }
    }
    Expect(')');
    Skip();
    if (at_ != text_.size()) Fail("unexpected '" + text_.substr(at_) + "' after the call");
    return call;
  }

 private:
  [[noreturn]] void Fail(const std::string& why) const {
    throw ProtocolError("URScript line " + std::to_string(line_) + ": " + why + " in '" + text_ +
                        "'");
  }
  char Peek() const { return at_ < text_.size() ? text_[at_] : '\0'; }
  void Skip() {
    while (at_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[at_]))) ++at_;
  }
  void Expect(char c) {
    Skip();
    if (Peek() != c) Fail(std::string("expected '") + c + "'");
    ++at_;
  }
  std::string Identifier() {
    Skip();
    const size_t begin = at_;
    while (at_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[at_])) || text_[at_] == '_')) {
      ++at_;
    }
    return text_.substr(begin, at_ - begin);
  }
  double Number() {
    Skip();
    const char* begin = text_.c_str() + at_;
    char* end = nullptr;
    const double value = std::strtod(begin, &end);
    if (end == begin) Fail("expected a number");
    if (!std::isfinite(value)) Fail("a number must be finite");
    at_ += static_cast<size_t>(end - begin);
    return value;
  }
  std::vector<double> List() {
    Expect('[');
    std::vector<double> values;
    Skip();
    if (Peek() != ']') {
      while (true) {
        values.push_back(Number());
        Skip();
        if (Peek() == ',') {
          ++at_;
          continue;
        }
        break;
      }
    }
    Expect(']');
    return values;
  }
  Argument Value() {
    Skip();
    Argument argument;
    if (Peek() == 'p' && at_ + 1 < text_.size() && text_[at_ + 1] == '[') {
      ++at_;
      argument.kind = Argument::Kind::kPose;
      argument.values = List();
      if (argument.values.size() != 6) Fail("a pose needs 6 numbers");
      return argument;
    }
    if (Peek() == '[') {
      argument.kind = Argument::Kind::kList;
      argument.values = List();
      return argument;
    }
    if (Peek() == '"') {
      argument.kind = Argument::Kind::kString;
      ++at_;
      while (at_ < text_.size() && text_[at_] != '"') argument.text.push_back(text_[at_++]);
      if (Peek() != '"') Fail("an unterminated string");
      ++at_;
      return argument;
    }
    if (std::isalpha(static_cast<unsigned char>(Peek()))) {
      const std::string word = Identifier();
      if (word == "True" || word == "False") {
        argument.kind = Argument::Kind::kBool;
        argument.flag = word == "True";
        return argument;
      }
      Fail("unsupported expression '" + word + "' (the subset takes literals only)");
    }
    argument.number = Number();
    return argument;
  }

  const std::string& text_;
  int line_;
  size_t at_ = 0;
};

std::string Fixed(double value) {
  char text[64];
  std::snprintf(text, sizeof text, "%.6f", value);
  return text;
}

template <size_t N>
std::string ListOf(const std::array<double, N>& values) {
  std::string out = "[";
  for (size_t i = 0; i < N; ++i) out += (i ? ", " : "") + Fixed(values[i]);
  return out + "]";
}

}  // namespace

Program Parse(const std::string& text) {
  Program program;
  std::istringstream lines(text);
  std::string raw;
  int number = 0;
  bool in_def = false;
  bool ended = false;
  while (std::getline(lines, raw)) {
    ++number;
    const size_t hash = raw.find('#');
    const std::string line = Trim(hash == std::string::npos ? raw : raw.substr(0, hash));
    if (line.empty()) continue;
    if (ended) {
      throw ProtocolError("URScript line " + std::to_string(number) + ": '" + line +
                          "' after the program's end");
    }
    if (line.rfind("def ", 0) == 0) {
      if (in_def || !program.calls.empty()) {
        throw ProtocolError("URScript line " + std::to_string(number) +
                            ": a def inside a program (the subset has one program)");
      }
      const size_t paren = line.find('(');
      if (paren == std::string::npos || line.size() < 2 || line.substr(line.size() - 3) != "():") {
        throw ProtocolError("URScript line " + std::to_string(number) + ": expected 'def name():'");
      }
      program.name = Trim(line.substr(4, paren - 4));
      in_def = true;
      continue;
    }
    if (line == "end") {
      if (!in_def)
        throw ProtocolError("URScript line " + std::to_string(number) + ": 'end' without def");
      in_def = false;
      ended = true;
      continue;
    }
    program.calls.push_back(LineParser(line, number).ParseCall());
  }
  if (in_def) throw ProtocolError("URScript: def " + program.name + "() has no end");
  return program;
}

std::string Movej(const Joints& q, double a, double v) {
  return "movej(" + ListOf(q) + ", a=" + Fixed(a) + ", v=" + Fixed(v) + ")";
}

std::string Movel(const UrPose& pose, double a, double v) {
  return "movel(p" + ListOf(pose) + ", a=" + Fixed(a) + ", v=" + Fixed(v) + ")";
}

std::string SetTcp(const UrPose& pose) {
  return "set_tcp(p" + ListOf(pose) + ")";
}

std::string SetToolDigitalOut(int pin, bool on) {
  return "set_tool_digital_out(" + std::to_string(pin) + ", " + (on ? "True" : "False") + ")";
}

std::string Sleep(double seconds) {
  return "sleep(" + Fixed(seconds) + ")";
}

std::string Wrap(const std::string& name, const std::vector<std::string>& lines) {
  std::string out = "def " + name + "():\n";
  for (const std::string& line : lines) out += "  " + line + "\n";
  return out + "end\n";
}

}  // namespace cairn::robot::ur::urscript
