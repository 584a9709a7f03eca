/* Native Embree 4 single-ray loop on the same rays as embreex, for the benchmark
 * `test_embreex_against_native_embree` (how close embreex comes to native Embree).
 * Declares the few Embree 4 types and calls it needs (no headers ship with embreex). */
#include <stdint.h>
#include <stddef.h>
typedef void* RTCDevice; typedef void* RTCScene; typedef void* RTCGeometry;
typedef struct { float org_x, org_y, org_z, tnear, dir_x, dir_y, dir_z, time, tfar; unsigned mask, id, flags; } RTCRay;
typedef struct { float Ng_x, Ng_y, Ng_z, u, v; unsigned primID, geomID, instID[1]; } RTCHit;
typedef struct __attribute__((aligned(16))) { RTCRay ray; RTCHit hit; } RTCRayHit;
RTCDevice rtcNewDevice(const char*); RTCScene rtcNewScene(RTCDevice); RTCGeometry rtcNewGeometry(RTCDevice, int);
void* rtcSetNewGeometryBuffer(RTCGeometry, int type, unsigned slot, int format, size_t stride, size_t count);
void rtcCommitGeometry(RTCGeometry); unsigned rtcAttachGeometry(RTCScene, RTCGeometry); void rtcCommitScene(RTCScene);
void rtcIntersect1(RTCScene, RTCRayHit*, void*);
static RTCScene scene;
void build(const float* v, int nv, const unsigned* f, int nf) {
  RTCDevice dev = rtcNewDevice(0); scene = rtcNewScene(dev); RTCGeometry g = rtcNewGeometry(dev, 0);
  float* vb = rtcSetNewGeometryBuffer(g, 1, 0, 0x9003, 12, nv); for (int i = 0; i < 3*nv; i++) vb[i] = v[i];
  unsigned* ib = rtcSetNewGeometryBuffer(g, 0, 0, 0x5003, 12, nf); for (int i = 0; i < 3*nf; i++) ib[i] = f[i];
  rtcCommitGeometry(g); rtcAttachGeometry(scene, g); rtcCommitScene(scene);
}
void cast(const float* o, const float* d, const float* tfar, int n, float* t, int* prim) {
  for (int i = 0; i < n; i++) {
    RTCRayHit rh; rh.ray.org_x=o[3*i]; rh.ray.org_y=o[3*i+1]; rh.ray.org_z=o[3*i+2]; rh.ray.tnear=0;
    rh.ray.dir_x=d[3*i]; rh.ray.dir_y=d[3*i+1]; rh.ray.dir_z=d[3*i+2]; rh.ray.time=0; rh.ray.tfar=tfar[i];
    rh.ray.mask=-1; rh.ray.id=0; rh.ray.flags=0; rh.hit.geomID=-1; rh.hit.primID=-1; rh.hit.instID[0]=-1;
    rtcIntersect1(scene, &rh, 0); t[i]=rh.ray.tfar; prim[i]=(int)rh.hit.primID;
  }
}
