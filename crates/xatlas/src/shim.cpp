// A two-function C interface to xatlas (jpcy/xatlas, vendored unmodified in ../vendor) for
// lumatlas: the charts and per-chart parametrisation of a triangle mesh, and the packing of
// given UV charts. The translation unit includes xatlas.cpp itself so that the charts can be
// read after ComputeCharts, before any packing rescales them (xatlas's output meshes exist only
// after PackCharts, which stretches each chart to whole texels).
#include "../vendor/xatlas.cpp"

// xatlas's progress as lumatlas takes it: the step (0: adding the mesh, 1: computing charts)
// and its percentage, from any of xatlas's threads. The caller's function never cancels.
typedef void (*lumatlas_progress)(int32_t step, int32_t percent, void *user);
struct ProgressTarget
{
	lumatlas_progress func;
	void *user;
};

static bool forward_progress(xatlas::ProgressCategory category, int progress, void *user)
{
	const ProgressTarget *target = (const ProgressTarget *)user;
	const int32_t step = category == xatlas::ProgressCategory::AddMesh ? 0 : 1;
	target->func(step, progress, target->user);
	return true;
}

extern "C" {

// Charts of a triangle mesh. positions: 3 floats per vertex; indices: 3 per face; materials:
// one per face (charts never cross materials). Writes face_chart[f] (the chart of face f, or -1
// when xatlas left the face out) and face_uv[6f .. 6f + 6] (its corners' chart UVs, in xatlas's
// parametric units). Returns the chart count, or -1 when xatlas refused the mesh.
// progress (may be null) gets each step's percentage as it moves.
int32_t lumatlas_xatlas_charts(const float *positions, uint32_t vertex_count,
                               const uint32_t *indices, uint32_t face_count,
                               const uint32_t *materials, int32_t *face_chart, float *face_uv,
                               lumatlas_progress progress, void *progress_user)
{
	xatlas::Atlas *atlas = xatlas::Create();
	ProgressTarget target = {progress, progress_user};
	if (progress)
		xatlas::SetProgressCallback(atlas, forward_progress, &target);
	xatlas::MeshDecl decl;
	decl.vertexPositionData = positions;
	decl.vertexPositionStride = 3 * sizeof(float);
	decl.vertexCount = vertex_count;
	decl.indexData = indices;
	decl.indexCount = 3 * face_count;
	decl.indexFormat = xatlas::IndexFormat::UInt32;
	decl.faceMaterialData = materials;
	if (xatlas::AddMesh(atlas, decl) != xatlas::AddMeshError::Success) {
		xatlas::Destroy(atlas);
		return -1;
	}
	xatlas::ComputeCharts(atlas);
	for (uint32_t f = 0; f < face_count; f++)
		face_chart[f] = -1;
	const xatlas::internal::param::Atlas &param = ((xatlas::Context *)atlas)->paramAtlas;
	int32_t chart_index = 0;
	for (uint32_t g = 0; g < param.chartGroupCount(0); g++) {
		const xatlas::internal::param::ChartGroup *group = param.chartGroupAt(0, g);
		for (uint32_t c = 0; c < group->chartCount(); c++, chart_index++) {
			const xatlas::internal::param::Chart *chart = group->chartAt(c);
			const xatlas::internal::Mesh *mesh = chart->unifiedMesh();
			for (uint32_t f = 0; f < mesh->faceCount(); f++) {
				const uint32_t source = chart->mapFaceToSourceFace(f);
				face_chart[source] = chart_index;
				for (uint32_t j = 0; j < 3; j++) {
					const uint32_t v = chart->originalVertexToUnifiedVertex(chart->originalVertices()[f * 3 + j]);
					const xatlas::internal::Vector2 &uv = mesh->texcoord(v);
					face_uv[source * 6 + j * 2 + 0] = uv.x;
					face_uv[source * 6 + j * 2 + 1] = uv.y;
				}
			}
		}
	}
	xatlas::Destroy(atlas);
	return chart_index;
}

// Packs UV charts into atlases of resolution × resolution texels. uvs: 2 floats per vertex, in
// texels; indices: 3 per face; charts: one id per face (faces of one id form one chart as long
// as they share UVs; ids also keep charts apart). padding: texels around each chart; rotate:
// allow 90° (transposed) placements. Writes vertex_atlas[v] (-1: not placed) and vertex_uv[2v]
// (the packed UV, texels). Returns the atlas count, or -1 when xatlas refused the mesh.
int32_t lumatlas_xatlas_pack(const float *uvs, uint32_t vertex_count, const uint32_t *indices,
                             uint32_t face_count, const uint32_t *charts, uint32_t padding,
                             uint32_t resolution, bool rotate, int32_t *vertex_atlas,
                             float *vertex_uv)
{
	xatlas::Atlas *atlas = xatlas::Create();
	xatlas::UvMeshDecl decl;
	decl.vertexUvData = uvs;
	decl.vertexStride = 2 * sizeof(float);
	decl.vertexCount = vertex_count;
	decl.indexData = indices;
	decl.indexCount = 3 * face_count;
	decl.indexFormat = xatlas::IndexFormat::UInt32;
	decl.faceMaterialData = charts;
	if (xatlas::AddUvMesh(atlas, decl) != xatlas::AddMeshError::Success) {
		xatlas::Destroy(atlas);
		return -1;
	}
	xatlas::ComputeCharts(atlas);
	xatlas::PackOptions options;
	options.padding = padding;
	options.texelsPerUnit = 1.0f;
	options.resolution = resolution;
	options.rotateChartsToAxis = false;
	options.rotateCharts = rotate;
	xatlas::PackCharts(atlas, options);
	const xatlas::Mesh &mesh = atlas->meshes[0];
	for (uint32_t v = 0; v < vertex_count; v++) {
		const xatlas::Vertex &vertex = mesh.vertexArray[v];
		vertex_atlas[vertex.xref] = vertex.atlasIndex;
		vertex_uv[2 * vertex.xref + 0] = vertex.uv[0];
		vertex_uv[2 * vertex.xref + 1] = vertex.uv[1];
	}
	const int32_t count = (int32_t)atlas->atlasCount;
	xatlas::Destroy(atlas);
	return count;
}

} // extern "C"
