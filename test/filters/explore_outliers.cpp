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
  auto c = toPcl(s);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(c); f.setNumberOfThreads(2); f.setMaxIterations(iters);
  f.setVoteScope(scope ? OutlierVoteScope::Mutual : OutlierVoteScope::Used);
  f.setWeightedVotes(weighted); f.setMaxVoterScale(maxsig); f.setRemoveUnsupported(unsup); f.setComponentRemoval(comps);
  f.setVoteFraction(frac); f.setComputeSurvivorModel(false);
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
    for(size_t i=0;i<N&&shown<10;++i) if(isout[i]&&dist[i]>=ign&&!rem[i]){ shown++; printf(" FN d=%.2fh\n", dist[i]/s.spacing);}
    shown=0;
    auto m = f.getInputModel();
    std::vector<float> hs; for(size_t i=0;i<N;++i) if(!isout[i]) hs.push_back((*m)[i].h); std::sort(hs.begin(),hs.end()); float hmed=hs[hs.size()/2];
    printf("median h_i of inliers %.2fh\n", hmed/s.spacing);
    for(size_t i=0;i<N&&shown<15;++i) if(!isout[i]&&rem[i]){ shown++; const auto& r=(*m)[i];
      auto idx=m->regionIndices(i); auto w=m->regionWeights(i); double tot=0, ag=0, agout=0, agrej=0; int nin=0,nout=0;
      for(size_t k=0;k<idx.size();++k){ size_t j=idx[k]; if(j==i||!(w[k]>0)) continue; if(!(*m)[j].estimated()) continue; bool inr=false; float wji=0; auto jj=m->regionIndices(j); auto wj=m->regionWeights(j); for(size_t q=0;q<jj.size();++q) if(jj[q]==i){inr=true;wji=wj[q];}
        tot+=w[k]; if(!(wji>0)){ ag+=w[k]; if(inr) agrej+=w[k]; else agout+=w[k]; } if(isout[j]) nout++; else nin++; }
      printf(" FP reason %d h_i %.2fh region %zu (in %d out %d) against %.2f (rejected %.2f, outside %.2f) sigma %.3f\n", (int)rs[i], r.h/s.spacing, idx.size(), nin, nout, ag/tot, agrej/tot, agout/tot, r.sigma);}
  }
}
