// GLES2 avatar drawing: shaders, buffers, per-frame upload of the deformed vertices.
#include "render/avatar_renderer.hpp"

#include <GLES2/gl2.h>

#include <cmath>
#include <string>

#include "render/egl_headless.hpp"
#include "render/gl_util.hpp"

namespace eriface {
namespace {

const char* kVertex = R"(
attribute vec3 a_pos;
attribute vec3 a_nrm;
attribute vec4 a_col;
uniform mat4 u_model;
uniform mat3 u_normal;
uniform mat4 u_viewProj;
varying vec3 v_nrm;
varying vec3 v_world;
varying vec4 v_col;
void main() {
  vec4 w = u_model * vec4(a_pos, 1.0);
  v_world = w.xyz;
  v_nrm = u_normal * a_nrm;
  v_col = a_col;
  gl_Position = u_viewProj * w;
}
)";

const char* kFragment = R"(
#ifdef GL_FRAGMENT_PRECISION_HIGH
precision highp float;
#else
precision mediump float;
#endif
uniform vec3 u_eye;
uniform vec3 u_keyDir;
uniform vec3 u_key;
uniform vec3 u_fillDir;
uniform vec3 u_fill;
uniform vec3 u_ambient;
varying vec3 v_nrm;
varying vec3 v_world;
varying vec4 v_col;
void main() {
  vec3 n = normalize(v_nrm);
  vec3 v = normalize(u_eye - v_world);
  if (dot(n, v) < 0.0) n = -n;  // inward-facing surfaces (the mouth) are lit from inside
  vec3 l = normalize(u_keyDir);
  // Wrapped diffuse: light bleeds a little past the terminator, as it does through skin.
  float wrap = 0.3;
  float kd = max(0.0, (dot(n, l) + wrap) / (1.0 + wrap));
  float fd = max(0.0, dot(n, normalize(u_fillDir)));
  float spec = v_col.a;
  float shininess = mix(10.0, 90.0, spec);
  vec3 h = normalize(l + v);
  float ks = pow(max(dot(n, h), 0.0), shininess) * spec * 0.6;
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.18;
  vec3 albedo = v_col.rgb;
  vec3 c = albedo * (u_ambient + u_key * kd + u_fill * fd) + u_key * ks + u_fill * rim;
  gl_FragColor = vec4(pow(clamp(c, 0.0, 1.0), vec3(1.0 / 1.15)), 1.0);
}
)";

}  // namespace

void interleavePositionsNormals(const Vec3* pos, const Vec3* nrm, size_t n, float* out) {
  for (size_t i = 0; i < n; ++i) {
    float* d = out + i * 6;
    d[0] = pos[i].x;
    d[1] = pos[i].y;
    d[2] = pos[i].z;
    d[3] = nrm[i].x;
    d[4] = nrm[i].y;
    d[5] = nrm[i].z;
  }
}

void SceneUniforms::locate(unsigned program) {
  model = glGetUniformLocation(program, "u_model");
  normal = glGetUniformLocation(program, "u_normal");
  viewProj = glGetUniformLocation(program, "u_viewProj");
  eye = glGetUniformLocation(program, "u_eye");
  keyDir = glGetUniformLocation(program, "u_keyDir");
  key = glGetUniformLocation(program, "u_key");
  fillDir = glGetUniformLocation(program, "u_fillDir");
  fill = glGetUniformLocation(program, "u_fill");
  ambient = glGetUniformLocation(program, "u_ambient");
}

void SceneUniforms::set(const Mat4& m, const Camera& cam, const Lighting& light, int viewportW, int viewportH) const {
  const float aspect = static_cast<float>(viewportW) / static_cast<float>(viewportH);
  const float dist = std::sqrt(dot(cam.eye - cam.target, cam.eye - cam.target));
  const Mat4 vp = Mat4::perspective(cam.fovYDeg * 3.14159265f / 180.0f, aspect, dist * 0.3f, dist * 3.0f) *
                  Mat4::lookAt(cam.eye, cam.target);
  float nm[9];
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) nm[c * 3 + r] = m(r, c);  // rigid: the rotation part
  glUniformMatrix4fv(model, 1, GL_FALSE, m.m.data());
  glUniformMatrix3fv(normal, 1, GL_FALSE, nm);
  glUniformMatrix4fv(viewProj, 1, GL_FALSE, vp.m.data());
  glUniform3f(eye, cam.eye.x, cam.eye.y, cam.eye.z);
  glUniform3f(keyDir, light.keyDir.x, light.keyDir.y, light.keyDir.z);
  glUniform3f(key, light.key.r, light.key.g, light.key.b);
  glUniform3f(fillDir, light.fillDir.x, light.fillDir.y, light.fillDir.z);
  glUniform3f(fill, light.fill.r, light.fill.g, light.fill.b);
  glUniform3f(ambient, light.ambient.r, light.ambient.g, light.ambient.b);
}

AvatarRenderer::AvatarRenderer(const Mesh& mesh) {
  program_ = buildGlProgram(kVertex, kFragment, "avatar");
  aPos_ = glGetAttribLocation(program_, "a_pos");
  aNrm_ = glGetAttribLocation(program_, "a_nrm");
  aCol_ = glGetAttribLocation(program_, "a_col");
  u_.locate(program_);

  vertexCount_ = mesh.vertexCount();
  indexCount_ = mesh.indexCount();
  staging_.resize(vertexCount_ * 6);
  glGenBuffers(1, &vboDynamic_);
  glBindBuffer(GL_ARRAY_BUFFER, vboDynamic_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(staging_.size() * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
  glGenBuffers(1, &vboStatic_);
  glBindBuffer(GL_ARRAY_BUFFER, vboStatic_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertexCount_ * sizeof(Rgba8)), mesh.colors().data(),
               GL_STATIC_DRAW);
  glGenBuffers(1, &ibo_);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indexCount_ * sizeof(Index)), mesh.indices().data(),
               GL_STATIC_DRAW);
  if (glGetError() != GL_NO_ERROR) throw RenderError("GLES2: buffer upload failed");
}

AvatarRenderer::~AvatarRenderer() {
  if (vboDynamic_) glDeleteBuffers(1, &vboDynamic_);
  if (vboStatic_) glDeleteBuffers(1, &vboStatic_);
  if (ibo_) glDeleteBuffers(1, &ibo_);
  if (program_) glDeleteProgram(program_);
}

Mat4 AvatarRenderer::headModel(const Avatar& av, const Mat3& r, Vec3 t) {
  const Vec3 p = av.tables.headPivot;
  // x' = R (x - p) + p + t
  return Mat4::fromRigid(r, p - r * p + t);
}

void AvatarRenderer::draw(const Mesh& mesh, const Mat4& model, const Camera& cam, const Lighting& light, int viewportW,
                          int viewportH, Rgb background) {
  interleavePositionsNormals(mesh.positions().data(), mesh.normals().data(), vertexCount_, staging_.data());
  glClearColor(background.r, background.g, background.b, 0.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glUseProgram(program_);

  u_.set(model, cam, light, viewportW, viewportH);

  glBindBuffer(GL_ARRAY_BUFFER, vboDynamic_);
  glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(staging_.size() * sizeof(float)), staging_.data());
  glEnableVertexAttribArray(static_cast<GLuint>(aPos_));
  glVertexAttribPointer(static_cast<GLuint>(aPos_), 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(static_cast<GLuint>(aNrm_));
  glVertexAttribPointer(static_cast<GLuint>(aNrm_), 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindBuffer(GL_ARRAY_BUFFER, vboStatic_);
  glEnableVertexAttribArray(static_cast<GLuint>(aCol_));
  glVertexAttribPointer(static_cast<GLuint>(aCol_), 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(Rgba8), nullptr);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(indexCount_), GL_UNSIGNED_SHORT, nullptr);
}

}  // namespace eriface
