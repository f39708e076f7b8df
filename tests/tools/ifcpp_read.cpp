// Reads an IFC file with IFC++ (Debian's libifcplusplus, the second independent reader of the
// IFC tests) and prints one line per entity class with its count, then the schema, whether the
// project and its units were found, and every warning or error the reader reported.
//   ifcpp_read FILE.ifc
#include <ifcpp/IFC4/include/IfcGloballyUniqueId.h>
#include <ifcpp/IFC4/include/IfcProduct.h>
#include <ifcpp/IFC4/include/IfcProject.h>
#include <ifcpp/IFC4/include/IfcRelFillsElement.h>
#include <ifcpp/IFC4/include/IfcRelVoidsElement.h>
#include <ifcpp/IFC4/include/IfcSpatialStructureElement.h>
#include <ifcpp/model/BuildingModel.h>
#include <ifcpp/model/UnitConverter.h>
#include <ifcpp/reader/ReaderSTEP.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

namespace {

int problems = 0;

std::string narrow(const std::wstring& w) {
  std::string s;
  for (const wchar_t c : w) s += c < 128 ? static_cast<char>(c) : '?';
  return s;
}

void on_message(void*, shared_ptr<StatusCallback::Message> m) {
  const bool error = m->m_message_type == StatusCallback::MESSAGE_TYPE_ERROR;
  const bool warning = m->m_message_type == StatusCallback::MESSAGE_TYPE_WARNING || m->m_message_type == StatusCallback::MESSAGE_TYPE_MINOR_WARNING;
  if (!error && !warning) { if (getenv("IFCPP_VERBOSE")) std::printf("msg %d: %s\n", int(m->m_message_type), narrow(m->m_message_text).c_str()); return; }
  ++problems;
  std::printf("%s: %s%s%s\n", error ? "error" : "warning", narrow(m->m_message_text).c_str(), m->m_entity ? " entity #" : "",
              m->m_entity ? std::to_string(m->m_entity->m_entity_id).c_str() : "");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: ifcpp_read FILE.ifc\n");
    return 2;
  }
  auto model = std::make_shared<BuildingModel>();
  auto reader = std::make_shared<ReaderSTEP>();
  model->setMessageCallBack(nullptr, &on_message);
  reader->setMessageCallBack(nullptr, &on_message);
  const std::string file = argv[1];
  try {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
      std::printf("error: cannot open %s\n", file.c_str());
      return 1;
    }
    std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    reader->loadModelFromString(content, model);
  } catch (const std::exception& e) {
    std::printf("error: %s\n", e.what());
    return 1;
  }
  std::map<std::string, int> counts;
  for (const auto& [id, entity] : model->getMapIfcEntities()) {
    if (entity) ++counts[entity->className()];
  }
  for (const auto& [name, n] : counts) std::printf("count %s %d\n", name.c_str(), n);
  // Attributes the reader could not resolve stay null: a product without its placement or
  // shape, a relation without its two ends, is a file the reader did not understand.
  for (const auto& [id, entity] : model->getMapIfcEntities()) {
    if (const auto product = dynamic_pointer_cast<IfcProduct>(entity)) {
      const bool spatial = dynamic_pointer_cast<IfcSpatialStructureElement>(entity) != nullptr;
      const std::string gid = product->m_GlobalId ? narrow(product->m_GlobalId->m_value) : "";
      std::printf("product %s #%d %s placement %d representation %d\n", entity->className(), id, gid.c_str(),
                  product->m_ObjectPlacement != nullptr, product->m_Representation != nullptr);
      if (gid.size() != 22 || !product->m_ObjectPlacement || (!spatial && !product->m_Representation)) {
        ++problems;
        std::printf("error: %s #%d lacks its GlobalId, placement or representation\n", entity->className(), id);
      }
    } else if (const auto voids = dynamic_pointer_cast<IfcRelVoidsElement>(entity)) {
      if (!voids->m_RelatingBuildingElement || !voids->m_RelatedOpeningElement) {
        ++problems;
        std::printf("error: IfcRelVoidsElement #%d lacks its wall or its opening\n", id);
      }
    } else if (const auto fills = dynamic_pointer_cast<IfcRelFillsElement>(entity)) {
      if (!fills->m_RelatingOpeningElement || !fills->m_RelatedBuildingElement) {
        ++problems;
        std::printf("error: IfcRelFillsElement #%d lacks its opening or its filling\n", id);
      }
    }
  }
  std::printf("schema %s\n", narrow(model->getIfcSchemaVersion().m_IFC_FILE_SCHEMA).c_str());
  std::printf("project %s\n", model->getIfcProject() ? "yes" : "no");
  std::printf("length_unit_factor %g\n", model->getUnitConverter()->getLengthInMeterFactor());
  std::printf("problems %d\n", problems);
  return problems == 0 ? 0 : 1;
}
