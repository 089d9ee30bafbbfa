// console.cpp - the console journal that names ldlt or spral in Ipopt's log (see console.hpp).
#include "console.hpp"

#include <cstdarg>
#include <cstdio>
#include <string>

namespace nlsolve {

namespace {

class RenamingConsole : public Ipopt::Journal {
 public:
  explicit RenamingConsole(const std::string& name)
      : Ipopt::Journal("console", Ipopt::J_ITERSUMMARY), named_("linear solver " + name) {}

 protected:
  void PrintImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* str) override { write(str); }

  void PrintfImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* pformat, va_list ap) override {
    va_list copy;
    va_copy(copy, ap);
    const int n = std::vsnprintf(nullptr, 0, pformat, copy);
    va_end(copy);
    if (n < 0) return;
    std::string text(static_cast<size_t>(n) + 1, '\0');
    std::vsnprintf(&text[0], text.size(), pformat, ap);
    text.resize(static_cast<size_t>(n));
    write(text);
  }

  void FlushBufferImpl() override { std::fflush(stdout); }

 private:
  // The banner is the one line that names the linear solver; every other line passes unchanged.
  void write(std::string text) const {
    static const std::string ma27 = "linear solver ma27";
    const size_t at = text.find(ma27);
    if (at != std::string::npos) text.replace(at, ma27.size(), named_);
    std::fputs(text.c_str(), stdout);
  }

  std::string named_;
};

}  // namespace

Ipopt::SmartPtr<Ipopt::IpoptApplication> make_application(const std::string& name) {
  if (name.empty()) return new Ipopt::IpoptApplication();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(false);
  // named "console", so Initialize and every solve set its levels from print_level
  Ipopt::SmartPtr<Ipopt::Journal> console = new RenamingConsole(name);
  console->SetAllPrintLevels(Ipopt::J_ITERSUMMARY);
  console->SetPrintLevel(Ipopt::J_DBG, Ipopt::J_NONE);
  app->Jnlst()->AddJournal(console);
  return app;
}

}  // namespace nlsolve
