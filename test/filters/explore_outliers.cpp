#include "../features/curvature_test_utils.h"
#include <locus/filters/irls_outlier_removal.h>
#include <chrono>
#include <cstdio>
using namespace locus;
int main(int argc, char** argv) {
  std::string shape = argc > 1 ? argv[1] : "torus";
  size_t n = argc > 2 ? atoi(argv[2]) : 10000;
  double outl = argc > 3 ? atof(argv[3]) : 0.2;
  double blob = argc > 4 ? atof(argv[4]) : 0.0;
  int iters = argc > 5 ? atoi(argv[5]) : 1;
  int scope = argc > 6 ? atoi(argv[6]) : 0;
  int weighted = argc > 7 ? atoi(argv[7]) : 1;
  double maxsig = argc > 8 ? atof(argv[8]) : 1.0;
  int unsup = argc > 9 ? atoi(argv[9]) : 1;
  int comps = argc > 10 ? atoi(argv[10]) : 1;
  double frac = argc > 11 ? atof(argv[11]) : 0.5;
  double noise = argc > 12 ? atof(argv[12]) : 0.25;
  auto sh = synth::makeShape(shape, {});
  synth::GeneratorOptions o; o.points = n; o.noise = noise; o.outlier_fraction = outl; o.blob_fraction = blob;
  auto s = synth::generate(*sh, o);
  if (getenv("EXACT")) o.normals = synth::NormalMode::Exact;
  s = synth::generate(*sh, o);
  auto c = toPcl(s);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(c); f.setNumberOfThreads(2); f.setMaxIterations(iters);
  f.setVoteScope(scope ? OutlierVoteScope::Mutual : OutlierVoteScope::Used);
  f.setWeightedVotes(weighted); f.setMaxVoterScale(maxsig); f.setRemoveUnsupported(unsup); f.setComponentRemoval(comps);
  f.setVoteFraction(frac);
  if (getenv("TAU")) f.setWeightThreshold(atof(getenv("TAU")));
  if (getenv("POS")) f.setAcceptance((OutlierAcceptance)atoi(getenv("POS"))); if (getenv("BAND")) f.setHeightBand(atof(getenv("BAND"))); f.setComputeSurvivorModel(false);
  auto t0 = std::chrono::steady_clock::now();
  pcl::Indices keep; f.filter(keep);
  double sec = std::chrono::duration<double>(std::chrono::steady_clock::now()-t0).count();
  const size_t N = c->size();
  double ign = 3*s.noise_sigma + 2*s.spacing;
  std::vector<bool> isout(N), rem(N,true); std::vector<double> dist(N,0);
  for(size_t i=0;i<N;++i){ isout[i]=s.points[i].outlier; if(isout[i]) dist[i]=sh->distance(s.points[i].position);}
  for(auto k: keep) rem[k]=false;
  auto sc=synth::outlierScores(rem,isout,dist,ign);
  const auto& r=f.getReport();
  printf("%s n=%zu out=%.2f blob=%.2f it=%d scope=%d w=%d sig=%.2f uns=%d comp=%d frac=%.2f | P %.4f R %.4f F1 %.4f (TP %zu FP %zu FN %zu ign %zu) | voted %zu iso %zu unsup %zu comp %zu (%zu) rounds %d h %.3gh time %.1fs\n",
    shape.c_str(), n, outl, blob, iters, scope, weighted, maxsig, unsup, comps, frac, sc.precision, sc.recall, sc.f1, sc.true_positives, sc.false_positives, sc.false_negatives, sc.ignored,
    r.voted_out, r.isolated_boundary, r.unsupported, r.small_components, r.components_removed, r.iterations, r.spacing/s.spacing, sec);
  if (getenv("DETAIL")) {
    const auto& rs = f.getRemovalReasons();
    int shown=0;
    auto m = f.getInputModel();
    for(size_t i=0;i<N&&shown<10;++i) if(isout[i]&&dist[i]>=ign&&!rem[i]){ shown++; const auto& r=(*m)[i];
      printf(" FN d=%.2fh h_i %.2fh sigma %.3f region %zu; used by:", dist[i]/s.spacing, r.h/s.spacing, r.sigma, m->regionIndices(i).size());
      int cnt=0; for(size_t j=0;j<N;++j){ if(j==i) continue; float wji=m->weight(j,(uint32_t)i); if(!(wji>0)) continue; const auto& rj=(*m)[j]; if(!(rj.sigma<=1.0)) continue; if(cnt++<6) printf(" [%s sig %.2f w %.4f d %.1fh wij %.4f]", isout[j]?"OUT":"in", rj.sigma, wji, (c->points[i].getVector3fMap()-c->points[j].getVector3fMap()).norm()/s.spacing, m->weight(i,(uint32_t)j)); }
      printf(" total %d\n", cnt);}
    { std::vector<float> rel[4]; for(size_t j=0;j<N;++j){ auto idx=m->regionIndices(j); auto w=m->regionWeights(j); double mj=idx.size(); if(!(*m)[j].estimated()) continue; if(!((*m)[j].sigma<=1.0)) continue;
        for(size_t k=0;k<idx.size();++k){ size_t i=idx[k]; if(i==j) continue; bool far = isout[i] && dist[i]>=ign; if (isout[i] && !far) continue; rel[(isout[j]?2:0)+(far?1:0)].push_back(w[k]*mj);} }
      const char* nm[4]={"in->in","in->farout","out->in","out->farout"};
      for(int c2=0;c2<4;++c2){ auto& v=rel[c2]; std::sort(v.begin(),v.end()); auto q=[&](double f){ return v.empty()?0.f:v[(size_t)(f*(v.size()-1))];};
        size_t z=0; for(float x: v) z+= x<=0; printf("%-12s n %zu zero %.3f  q01 %.4f q05 %.4f q10 %.4f q25 %.4f q50 %.4f q75 %.4f q90 %.4f q99 %.4f\n", nm[c2], v.size(), (double)z/v.size(), q(.01),q(.05),q(.1),q(.25),q(.5),q(.75),q(.9),q(.99)); } }
    if (getenv("DEBUGVOTE")) {
      std::vector<Eigen::Vector3f> pos(N); for(size_t i=0;i<N;++i) pos[i]=c->points[i].getVector3fMap();
      std::vector<uint8_t> act(N,1); std::vector<OutlierReason> rr(N, OutlierReason::Kept);
      detail::OutlierRules ru; if (getenv("POS")) ru.acceptance=(OutlierAcceptance)atoi(getenv("POS")); auto res = detail::classifyOutliers(*m, pos, act, ru, 2, rr);
      int sh2=0; for(size_t i=0;i<N&&sh2<20;++i) if(!isout[i] && rr[i]!=OutlierReason::Kept){ sh2++; const auto& r=(*m)[i];
        printf(" DBG FP reason %d against %.2f h_i %.2fh sigma %.3f noise %.2f k1 %.3f k2 %.3f conf %.3f\n", (int)rr[i], res.against[i], r.h/s.spacing, r.sigma, sh->distance(s.points[i].position)/s.noise_sigma, r.k1, r.k2, r.confidence); }
      std::vector<float> af; for(size_t i=0;i<N;++i) if(!isout[i] && std::isfinite(res.against[i])) af.push_back(res.against[i]); std::sort(af.begin(),af.end());
      printf(" inlier against q50 %.3f q90 %.3f q99 %.3f q999 %.3f\n", af[af.size()/2], af[af.size()*9/10], af[af.size()*99/100], af[af.size()*999/1000]);
    }
    shown=0;
    std::vector<float> hs; for(size_t i=0;i<N;++i) if(!isout[i]) hs.push_back((*m)[i].h); std::sort(hs.begin(),hs.end()); float hmed=hs[hs.size()/2];
    printf("median h_i of inliers %.2fh\n", hmed/s.spacing);
    for(size_t i=0;i<N&&shown<15;++i) if(!isout[i]&&rem[i]){ shown++; const auto& r=(*m)[i];
      auto idx=m->regionIndices(i); auto w=m->regionWeights(i); double tot=0, ag=0, agout=0, agrej=0; int nin=0,nout=0;
      for(size_t k=0;k<idx.size();++k){ size_t j=idx[k]; if(j==i||!(w[k]>0)) continue; if(!(*m)[j].estimated()) continue; bool inr=false; float wji=0; auto jj=m->regionIndices(j); auto wj=m->regionWeights(j); for(size_t q=0;q<jj.size();++q) if(jj[q]==i){inr=true;wji=wj[q];}
        tot+=w[k]; if(!(wji>0)){ ag+=w[k]; if(inr) agrej+=w[k]; else agout+=w[k]; } if(isout[j]) nout++; else nin++; }
      printf(" FP noise %.2f sigma, bnd %d min %zu ", sh->distance(s.points[i].position)/s.noise_sigma, (int)(r.flags&1), m->minimumNeighbourhood(i).size());
      printf(" FP reason %d h_i %.2fh region %zu (in %d out %d) against %.2f (rejected %.2f, outside %.2f) sigma %.3f\n", (int)rs[i], r.h/s.spacing, idx.size(), nin, nout, ag/tot, agrej/tot, agout/tot, r.sigma);}
  }
}
