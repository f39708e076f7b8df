// The FM database (issue 13): a real SQLite file other tools read, all-or-nothing writes (also
// under SIGKILL), schema versions, CSV and JSON exchange, and the errors a facility manager's
// files provoke, each naming the item, line or key.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>

#include "tlsbim/fmdb/database.hpp"
#include "tlsbim/fmdb/exchange.hpp"

namespace tlsbim {
namespace {

namespace fs = std::filesystem;

fs::path fresh(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tlsbim-fmdb-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

fmdb::ModelRecord table_model() {
  fmdb::ModelRecord m;
  m.name = "table-120x80";
  m.cls = "table";
  m.geometry.length = 1.2;
  m.geometry.width = 0.8;
  m.geometry.thickness = 0.03;
  m.geometry.height = 0.74;
  m.geometry.legs = 4;
  m.geometry.leg = 0.05;
  m.mesh = make_box(Eigen::Vector3f(-0.6f, -0.4f, 0.71f), Eigen::Vector3f(0.6f, 0.4f, 0.74f), 0);
  return m;
}

std::vector<fmdb::ItemRecord> two_items() {
  return {{"T1", "E28011700000020A1B2C3D41", "table", "table-120x80", "living", "in use"},
          {"T2", "E28011700000020A1B2C3D42", "table", "table-120x80", "kitchen", "in use"}};
}

std::string run_shell(const std::string& command) {
  std::string out;
  FILE* p = ::popen(("{ " + command + "; } 2>&1").c_str(), "r");
  if (p == nullptr) return "popen failed";
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  ::pclose(p);
  return out;
}

TEST(Fmdb, RecordsSurviveReopeningAndTheSqliteShellReadsThem) {
  const fs::path dir = fresh("roundtrip");
  {
    auto db = fmdb::Database::open(dir / "site.fmdb", fmdb::OpenMode::create);
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_EQ(db->schema_version(), fmdb::kSchemaVersion);
    ASSERT_TRUE(db->put({table_model()}, two_items())) << "put";
  }
  auto db = fmdb::Database::open(dir / "site.fmdb");
  ASSERT_TRUE(db) << db.error().message;
  auto items = db->items();
  ASSERT_TRUE(items);
  ASSERT_EQ(items->size(), 2u);
  EXPECT_EQ((*items)[1].room, "kitchen");
  auto living = db->items("living");
  ASSERT_TRUE(living);
  ASSERT_EQ(living->size(), 1u);
  // By tag, whatever its case, or by FM id.
  auto by_tag = db->find_item("e28011700000020a1b2c3d42");
  ASSERT_TRUE(by_tag && by_tag->has_value());
  EXPECT_EQ((*by_tag)->fm_id, "T2");
  auto model = db->find_model("table-120x80");
  ASSERT_TRUE(model && model->has_value());
  EXPECT_EQ((*model)->geometry.legs, 4);
  EXPECT_DOUBLE_EQ((*model)->geometry.height, 0.74);
  EXPECT_EQ((*model)->mesh.triangles.size(), table_model().mesh.triangles.size());
  EXPECT_EQ((*model)->mesh.vertices[3], table_model().mesh.vertices[3]);
  // Another tool: Debian's sqlite3 shell (scripts/setup.sh installs it).
  const std::string shell = run_shell("sqlite3 " + (dir / "site.fmdb").string() + " 'PRAGMA user_version; SELECT fm_id, tag, room FROM items ORDER BY fm_id;'");
  EXPECT_EQ(shell, "1\nT1|E28011700000020A1B2C3D41|living\nT2|E28011700000020A1B2C3D42|kitchen\n");
  fs::remove_all(dir);
}

TEST(Fmdb, ARefusedWriteChangesNothing) {
  const fs::path dir = fresh("refused");
  auto db = fmdb::Database::open(dir / "site.fmdb", fmdb::OpenMode::create);
  ASSERT_TRUE(db);
  ASSERT_TRUE(db->put({table_model()}, two_items()));
  // Two items with one tag: the message names both; neither is written.
  std::vector<fmdb::ItemRecord> clash = {{"C1", "E280AA", "chair", "", "living", "in use"}, {"C2", "e280aa", "chair", "", "living", "in use"}};
  clash[1].tag = "E280AA";
  const Status same_tag = db->put({}, clash);
  ASSERT_FALSE(same_tag);
  EXPECT_NE(same_tag.error().message.find("item 'C2': tag E280AA is already item 'C1'"), std::string::npos) << same_tag.error().message;
  // A tag already in the database on another item.
  const Status taken = db->put({}, {{"C3", "E28011700000020A1B2C3D41", "chair", "", "living", "in use"}});
  ASSERT_FALSE(taken);
  EXPECT_NE(taken.error().message.find("item 'C3'"), std::string::npos) << taken.error().message;
  // A good item before one whose model is unknown: the whole write is refused.
  const Status unknown = db->put({}, {{"C4", "E280BB", "chair", "", "living", "in use"}, {"C5", "E280CC", "chair", "chair-nowhere", "living", "in use"}});
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("model 'chair-nowhere' is not in the database"), std::string::npos) << unknown.error().message;
  const Status bad_class = db->put({}, {{"X1", "", "sofa", "", "living", "in use"}});
  ASSERT_FALSE(bad_class);
  EXPECT_NE(bad_class.error().message.find("unknown class 'sofa'"), std::string::npos);
  auto items = db->items();
  ASSERT_TRUE(items);
  EXPECT_EQ(items->size(), 2u);  // T1 and T2 only
  fs::remove_all(dir);
}

TEST(Fmdb, ANewerSchemaOrAnotherFileIsRefusedAndLeftAlone) {
  const fs::path dir = fresh("schema");
  { ASSERT_TRUE(fmdb::Database::open(dir / "site.fmdb", fmdb::OpenMode::create)); }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "site.fmdb").string().c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, "PRAGMA user_version = 7", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(raw);
  const auto size = fs::file_size(dir / "site.fmdb");
  auto newer = fmdb::Database::open(dir / "site.fmdb");
  ASSERT_FALSE(newer);
  EXPECT_NE(newer.error().message.find("schema version 7 is newer than this tlsbim reads (1)"), std::string::npos) << newer.error().message;
  EXPECT_EQ(fs::file_size(dir / "site.fmdb"), size);
  std::ofstream(dir / "notes.fmdb") << "FMId,TagEPC\nT1,E280\n";
  auto text = fmdb::Database::open(dir / "notes.fmdb");
  ASSERT_FALSE(text);
  EXPECT_NE(text.error().message.find("notes.fmdb: not an SQLite database"), std::string::npos) << text.error().message;
  auto missing = fmdb::Database::open(dir / "none.fmdb");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("tlsbim fmdb init"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "none.fmdb"));
  fs::remove_all(dir);
}

// A writer killed (SIGKILL) in the middle of its imports: every import is in the file whole
// or not at all, and the file is sound.
TEST(Fmdb, AKilledImportLeavesWholeImportsOnly) {
  const fs::path dir = fresh("killed");
  { ASSERT_TRUE(fmdb::Database::open(dir / "site.fmdb", fmdb::OpenMode::create)); }
  constexpr int kBatch = 5000;
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto db = fmdb::Database::open(dir / "site.fmdb");
    if (!db) ::_exit(3);
    for (int b = 0;; ++b) {
      std::vector<fmdb::ItemRecord> batch;
      for (int i = 0; i < kBatch; ++i) {
        const std::string id = "I" + std::to_string(b) + "-" + std::to_string(i);
        batch.push_back({id, "", "chair", "", "r", "in use"});
      }
      if (!db->put({}, batch)) ::_exit(4);
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the child is writing; when it is killed does not matter
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  auto db = fmdb::Database::open(dir / "site.fmdb");
  ASSERT_TRUE(db) << db.error().message;
  auto items = db->items();
  ASSERT_TRUE(items) << items.error().message;
  std::printf("killed writer: %zu items in whole imports of %d\n", items->size(), kBatch);
  EXPECT_EQ(items->size() % kBatch, 0u);
  EXPECT_EQ(run_shell("sqlite3 " + (dir / "site.fmdb").string() + " 'PRAGMA integrity_check;'"), "ok\n");
  fs::remove_all(dir);
}

TEST(FmdbExchange, CsvRoundTripAndTheErrorsOfAHandMadeOne) {
  const fs::path dir = fresh("csv");
  std::vector<fmdb::ItemRecord> items = two_items();
  items[1].room = "kitchen, north";  // a comma inside a field
  ASSERT_TRUE(fmdb::write_items_csv(dir / "items.csv", items));
  auto back = fmdb::read_items_csv(dir / "items.csv");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ((*back)[1].room, "kitchen, north");
  EXPECT_EQ((*back)[0].tag, items[0].tag);
  // Columns in another order, another case, no Status, a lower-case tag.
  std::ofstream(dir / "mine.csv") << "# exported from the FM spreadsheet\nroom,fmid,class,model,tagepc\nliving,W1,Wardrobe,wardrobe-100,e280cafe\n";
  auto mine = fmdb::read_items_csv(dir / "mine.csv");
  ASSERT_TRUE(mine) << mine.error().message;
  EXPECT_EQ((*mine)[0].tag, "E280CAFE");
  EXPECT_EQ((*mine)[0].cls, "wardrobe");
  EXPECT_EQ((*mine)[0].status, "in use");
  std::ofstream(dir / "no-room.csv") << "FMId,TagEPC,Class,Model\nT1,E280,table,table-120x80\n";
  auto no_room = fmdb::read_items_csv(dir / "no-room.csv");
  ASSERT_FALSE(no_room);
  EXPECT_NE(no_room.error().message.find("no-room.csv:1: the header has no 'Room' column"), std::string::npos) << no_room.error().message;
  std::ofstream(dir / "short.csv") << "FMId,TagEPC,Class,Model,Room\nT1,E280,table,table-120x80,living\nT2,E281,table\n";
  auto short_row = fmdb::read_items_csv(dir / "short.csv");
  ASSERT_FALSE(short_row);
  EXPECT_NE(short_row.error().message.find("short.csv:3: 3 fields, the header has 5"), std::string::npos) << short_row.error().message;
  fs::remove_all(dir);
}

TEST(FmdbExchange, JsonRoundTripAndABrokenMesh) {
  const fs::path dir = fresh("json");
  ASSERT_TRUE(fmdb::write_exchange_json(dir / "site.json", {{table_model()}, two_items()}));
  auto back = fmdb::read_exchange_json(dir / "site.json");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->models.size(), 1u);
  EXPECT_EQ(back->models[0].geometry.legs, 4);
  EXPECT_EQ(back->models[0].mesh.triangles.size(), table_model().mesh.triangles.size());
  EXPECT_EQ(back->items[1].fm_id, "T2");
  std::ofstream(dir / "broken.json") << R"({"format": "tlsbim-fmdb/1", "models": [{"name": "m", "class": "table", "geometry": {"legs": 4},
    "mesh": {"vertices": [[0,0,0],[1,0,0],[0,1,0]], "triangles": [[0,1,3]]}}]})";
  auto broken = fmdb::read_exchange_json(dir / "broken.json");
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.error().message.find("models[0] (m): mesh.triangles[0] does not name three of its 3 vertices"), std::string::npos)
      << broken.error().message;
  std::ofstream(dir / "nomesh.json") << R"({"format": "tlsbim-fmdb/1", "models": [{"name": "m", "class": "table"}]})";
  auto nomesh = fmdb::read_exchange_json(dir / "nomesh.json");
  ASSERT_FALSE(nomesh);
  EXPECT_NE(nomesh.error().message.find("models[0] (m): no 'mesh'"), std::string::npos) << nomesh.error().message;
  fs::remove_all(dir);
}

TEST(FmdbCli, InitImportListShowExport) {
  const fs::path dir = fresh("cli");
  const std::string exe = TLSBIM_EXE;
  const std::string db = (dir / "site.fmdb").string();
  ASSERT_TRUE(fmdb::write_exchange_json(dir / "site.json", {{table_model()}, two_items()}));
  EXPECT_NE(run_shell(exe + " fmdb init " + db).find("at schema 1"), std::string::npos);
  EXPECT_NE(run_shell(exe + " fmdb import " + db + " " + (dir / "site.json").string()).find("imported 1 models and 2 items"), std::string::npos);
  const std::string list = run_shell(exe + " fmdb list " + db + " --room kitchen");
  EXPECT_NE(list.find("T2"), std::string::npos) << list;
  EXPECT_EQ(list.find("T1 "), std::string::npos) << list;
  const std::string mesh_line = "mesh    " + std::to_string(table_model().mesh.vertices.size()) + " vertices, " +
                                std::to_string(table_model().mesh.triangles.size()) + " triangles";
  const std::string shown = run_shell(exe + " fmdb show " + db + " T1");
  EXPECT_NE(shown.find(mesh_line), std::string::npos) << shown;
  EXPECT_NE(run_shell(exe + " fmdb show " + db + " NOPE").find("no item with FM id or tag 'NOPE'"), std::string::npos);
  std::ofstream(dir / "clash.csv") << "FMId,TagEPC,Class,Model,Room\nC1,E28011700000020A1B2C3D41,chair,,living\n";
  const std::string clash = run_shell(exe + " fmdb import " + db + " " + (dir / "clash.csv").string() + "; echo rc=$?");
  EXPECT_NE(clash.find("item 'C1'"), std::string::npos) << clash;
  EXPECT_NE(clash.find("nothing imported"), std::string::npos) << clash;
  EXPECT_NE(clash.find("rc=1"), std::string::npos) << clash;
  EXPECT_NE(run_shell(exe + " fmdb export " + db + " " + (dir / "out.csv").string()).find("2 items"), std::string::npos);
  auto exported = fmdb::read_items_csv(dir / "out.csv");
  ASSERT_TRUE(exported) << exported.error().message;
  EXPECT_EQ(exported->size(), 2u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tlsbim
