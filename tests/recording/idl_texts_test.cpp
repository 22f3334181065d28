// The schema texts a recording carries: one per topic type, self-contained (no #include left,
// the constants the sequences are bounded by included once), defining the type they name.
#include "recording/idl_texts.h"

#include <gtest/gtest.h>

#include <string>

#include "dds/topics.h"

namespace lvt::recording {
namespace {

std::size_t Count(std::string_view text, std::string_view what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string_view::npos; at = text.find(what, at + 1))
    ++n;
  return n;
}

TEST(IdlTexts, EveryTopicTypeHasOneSelfContainedText) {
  int topics = 0;
  dds::ForEachTopicType([&]<typename T>() {
    const std::string type = dds::TopicTraits<T>::Descriptor()->m_typename;
    SCOPED_TRACE(type);
    ++topics;
    const std::string_view text = SelfContainedIdlFor(type);
    ASSERT_FALSE(text.empty());
    EXPECT_EQ(Count(text, "#include"), 0u);
    const std::string name = type.substr(type.rfind(':') + 1);
    EXPECT_EQ(Count(text, "struct " + name + " {"), 1u);
    // types.idl inlined exactly once, however many files include it.
    EXPECT_EQ(Count(text, "const unsigned short MAX_MARKERS"), 1u);
    EXPECT_EQ(SelfContainedIdlFor(name), text) << "the unqualified name finds the same text";
  });
  EXPECT_EQ(topics, 13);
}

TEST(IdlTexts, UnknownTypeHasNoText) {
  EXPECT_TRUE(SelfContainedIdlFor("lvt::NoSuchType").empty());
  EXPECT_TRUE(SelfContainedIdlFor("").empty());
  EXPECT_TRUE(SelfContainedIdlFor("lvt::").empty());
}

}  // namespace
}  // namespace lvt::recording
